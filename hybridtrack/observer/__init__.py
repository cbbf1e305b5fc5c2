"""The observer: reliability signals and the hybrid trackers that hand control between trackers.

>>> from hybridtrack.observer import gps_reliable
>>> from hybridtrack.sensors import GnssFix
>>> fix = GnssFix(time_of_day=0.0, lat=35.7, lon=128.45, quality=4, hdop=0.9, satellites=12, stamp=0.0)
>>> gps_reliable(fix, now=0.1), gps_reliable(fix, now=2.0)  # RTK fixed and fresh; then stale
(True, False)
"""

from hybridtrack.observer.hybrid import IMPROVED, PAPER, Hybrid, HybridParams
from hybridtrack.observer.reliability import gps_reliable, lane_reliable

__all__ = ["IMPROVED", "PAPER", "Hybrid", "HybridParams", "gps_reliable", "lane_reliable"]

"""The three signals the observer reads (paper Table 2, equation 7, SPEC sections 4 and 7)."""

from __future__ import annotations

from hybridtrack.sensors.nmea import QUALITY_RTK_FIXED, GnssFix
from hybridtrack.trackers.heading import HDOP_LIMIT  # paper: HDOP of 3 or less (Table 2)


def gps_reliable(fix: GnssFix | None, now: float | None = None, max_age: float = 0.5) -> bool:
    """Paper Table 2: 1 iff the GGA fix quality is RTK fixed (4) and HDOP < 3 (and the fix is fresh)."""
    if fix is None or not fix.has_position:
        return False
    if now is not None and fix.stamp is not None and now - fix.stamp > max_age:
        return False
    return fix.quality == QUALITY_RTK_FIXED and fix.hdop < HDOP_LIMIT


def lane_reliable(lanes) -> bool:
    """Equation 7: a vision path exists and |its offset at the vehicle| < lane width / 5.

    >>> lane_reliable(None)
    False
    """
    return lanes is not None and lanes.path is not None and bool(lanes.lane_reliability)

"""A tracker of your own, run by hybridtrack's bench and campaigns by its file's path (from the
repository's root here; any relative or absolute path to the file works):

    hybridtrack bench --scenario slight_curve --tracker examples/my_tracker.py:make_tracker --tracker stanley-gps

(an installed package names it in its entry points instead, then ``--tracker gentle-stanley``:
``[project.entry-points."hybridtrack.trackers"] gentle-stanley = "my_pkg.my_tracker:make_tracker"``).
"""

from dataclasses import replace

from hybridtrack.trackers import STANLEY, LocalizationParams, Stanley
from hybridtrack.trackers.localization import gnss_pose


class GentleStanley:
    """Stanley on the HD map's path with PythonRobotics' cross-track gain (k = 0.5 /s, ours 1.5)."""

    name, rate_hz, needs = "gentle-stanley", 10.0, frozenset({"gnss", "imu"})

    def __init__(self, vehicle, hdmap, k=0.5):
        self.vehicle, self.hdmap = vehicle, hdmap
        self.stanley = Stanley(vehicle, replace(STANLEY, k=k))
        self.reset()

    def reset(self, steer=0.0):
        self.stanley.reset(steer)
        self.station = None  # [m] where on the map the car was last matched

    def command(self, obs):
        pose = gnss_pose(obs, self.vehicle.gnss_x, self.hdmap.utm_zone, LocalizationParams())
        self.station = self.hdmap.project(pose.x, pose.y, self.station).s
        rows, lo = self.hdmap.waypoints(self.station, 30)  # the map's 30 points ahead, 1 m apart
        return self.stanley.steer(rows[lo : lo + 30], (pose.x, pose.y, pose.yaw), pose.v)


def make_tracker(vehicle, hdmap, **params):
    """The factory: hybridtrack calls it with the vehicle's parameters and the HD map of each run."""
    return GentleStanley(vehicle, hdmap, **params)

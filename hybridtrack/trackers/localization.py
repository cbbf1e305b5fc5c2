"""The vehicle's pose from GNSS (parsed NMEA) and IMU yaw, as the GPS trackers compute it.

The fix gives the antenna position; the lever arm is removed with the IMU yaw, and the pose is
carried forward from the fix's time stamp to now with the wheel speed (dead reckoning over the
10 Hz gap and the GNSS latency). Stale or missing data raise ObservationError.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from hybridtrack.errors import ObservationError
from hybridtrack.sensors.gnss import antenna_to_rear_axle, fix_to_utm
from hybridtrack.trackers.base import Observation


@dataclass(frozen=True)
class LocalizationParams:
    max_gnss_age: float = 0.5  # [s] older fixes are stale
    max_imu_age: float = 0.1  # [s]


class Pose(NamedTuple):  # a tuple: made every cycle, several times faster than a frozen dataclass
    x: float  # [m] rear axle, UTM
    y: float
    yaw: float  # [rad]
    v: float  # [m/s]


def check_motion(obs: Observation) -> None:
    if not math.isfinite(obs.speed):
        raise ObservationError(f"speed is not finite: {obs.speed}")
    if obs.imu is not None and not math.isfinite(obs.imu.yaw):
        raise ObservationError(f"IMU yaw is not finite: {obs.imu.yaw}")


def gnss_pose(obs: Observation, lever_x: float, utm_zone: int, params: LocalizationParams) -> Pose:
    """The rear-axle pose now from the latest fix and IMU sample."""
    check_motion(obs)
    fix, imu = obs.gnss, obs.imu
    if imu is None:
        raise ObservationError("no IMU sample yet")
    if obs.t - imu.stamp > params.max_imu_age:
        raise ObservationError(f"IMU data is stale ({obs.t - imu.stamp:.2f} s old)")
    if fix is None or fix.stamp is None:
        raise ObservationError("no GNSS fix yet")
    if not fix.has_position:
        raise ObservationError(f"GNSS has no position (fix quality {fix.quality})")
    age = obs.t - fix.stamp
    if age > params.max_gnss_age:
        raise ObservationError(f"GNSS data is stale ({age:.2f} s old)")
    ax, ay = fix_to_utm(fix, utm_zone)
    x, y = antenna_to_rear_axle(ax, ay, imu.yaw, lever_x)
    step = obs.speed * max(age, 0.0)
    return Pose(x + step * math.cos(imu.yaw), y + step * math.sin(imu.yaw), imu.yaw, obs.speed)


class GpsPathClient:
    """What both GPS trackers do first each cycle: the pose from GNSS and IMU, its station on the
    HD map (followed from the last one), and the map's 30 waypoints ahead of it."""

    def __init__(self, hdmap, lever_x: float, utm_zone: int, params: LocalizationParams | None = None):
        self.hdmap = hdmap
        self.lever_x = lever_x
        self.utm_zone = utm_zone
        self.params = params or LocalizationParams()
        self.reset()

    def reset(self) -> None:
        self.s: float | None = None  # [m] the station last matched

    def locate(self, obs: Observation):
        """(pose, waypoints (30, 2) UTM); raises ObservationError or PathError."""
        pose = gnss_pose(obs, self.lever_x, self.utm_zone, self.params)
        proj = self.hdmap.project(pose.x, pose.y, self.s, window=4.0 if self.s is not None else 8.0)
        self.s = proj.s
        return pose, self.hdmap.global_path(proj.s)

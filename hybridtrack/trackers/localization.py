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
from hybridtrack.sensors.gnss import fix_to_utm
from hybridtrack.trackers.base import Observation

N_WAYPOINTS = 30  # the paper's global path: 30 map points, 1 m apart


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
    """The rear-axle pose now from the latest fix and IMU sample. It runs every cycle of both GPS
    trackers, so ``check_motion``, ``fix_to_utm``'s shortcut and ``antenna_to_rear_axle`` are
    written out here (their calls cost 1-2 us inside the loop, where the budget is 30 us)."""
    v, fix, imu = obs.speed, obs.gnss, obs.imu
    if not math.isfinite(v):
        raise ObservationError(f"speed is not finite: {v}")
    if imu is None:
        raise ObservationError("no IMU sample yet")
    yaw = imu.yaw
    if not math.isfinite(yaw):
        raise ObservationError(f"IMU yaw is not finite: {yaw}")
    if obs.t - imu.stamp > params.max_imu_age:
        raise ObservationError(f"IMU data is stale ({obs.t - imu.stamp:.2f} s old)")
    if fix is None or fix.stamp is None:
        raise ObservationError("no GNSS fix yet")
    if not fix.has_position:
        raise ObservationError(f"GNSS has no position (fix quality {fix.quality})")
    age = obs.t - fix.stamp
    if age > params.max_gnss_age:
        raise ObservationError(f"GNSS data is stale ({age:.2f} s old)")
    ax, ay = fix.utm if fix.utm is not None else fix_to_utm(fix, utm_zone)
    # the antenna's lever arm removed, then carried forward over the fix's age with the wheel speed
    c, sn = math.cos(yaw), math.sin(yaw)
    step = v * age if age > 0.0 else 0.0
    return Pose(ax - c * lever_x + step * c, ay - sn * lever_x + step * sn, yaw, v)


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
        """(pose, rows, lo): the map's 30 waypoints ahead are rows[lo : lo + 30] (UTM, see
        ``HDMap.waypoints``); raises ObservationError or PathError."""
        pose = gnss_pose(obs, self.lever_x, self.utm_zone, self.params)
        s = self.hdmap.project(pose.x, pose.y, self.s, 4.0 if self.s is not None else 8.0).s
        self.s = s
        return (pose, *self.hdmap.waypoints(s, N_WAYPOINTS))

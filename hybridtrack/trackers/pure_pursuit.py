"""The modified Pure pursuit (paper section III-C): on the vision path (``pp-vision``) and on the
HD-map path moved into the vehicle frame with GNSS and IMU (``pp-gps``).

One cycle: look-ahead ld(v) -> target point interpolated between the two path points that
bracket ld -> delta = atan(2 L sin(alpha) / ld) -> PID-based filter with anti-windup -> the
steering-rate compensation of Algorithm 2 -> the angle limit. See docs/trackers.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridtrack.errors import ObservationError, PathError
from hybridtrack.maps.scenario import Scenario
from hybridtrack.trackers.base import Observation, SteeringCommand, register
from hybridtrack.trackers.filters import PidFilter, rate_compensate
from hybridtrack.trackers.geometry import _target, check_path, lookahead_distance, pure_pursuit_angle
from hybridtrack.trackers.localization import N_WAYPOINTS, GpsPathClient, LocalizationParams, check_motion
from hybridtrack.vehicle.params import VehicleParams


@dataclass(frozen=True)
class PurePursuitParams:
    rate_hz: float  # [Hz] control rate
    kp: float  # [1/s] PID-based filter (see filters.PidFilter)
    ki: float  # [1/s^2]
    kd: float  # [-]
    i_clamp: float = 0.07  # [rad s] anti-windup clamp of the integral
    max_rate: float = 0.35  # [rad/s] Algorithm 2: threshold T = max_rate / rate_hz per cycle
    max_lane_age: float = 0.25  # [s] vision paths older than this are stale
    understeer: bool = True  # add the car's understeer for the arc's lateral acceleration (beyond the paper)

    @property
    def threshold(self) -> float:
        return self.max_rate / self.rate_hz


# Tuned defaults (tools/tune_trackers.py; docs/trackers.md says why). The authors' starting
# values were vision 0.95 / 0.01 / 0.03 at 20 Hz and GPS 2.7 / 0.13 / 0.03 at 10 Hz.
PP_VISION = PurePursuitParams(rate_hz=20.0, kp=8.0, ki=0.01, kd=0.03)
PP_GPS = PurePursuitParams(rate_hz=10.0, kp=1.5, ki=0.13, kd=0.03)


class PurePursuit:
    """The shared core: a vehicle-frame path and the speed in, a filtered steering angle out."""

    needs: frozenset[str] = frozenset()

    def __init__(self, vehicle: VehicleParams, params: PurePursuitParams):
        self.vehicle = vehicle
        self.p = params
        self.rate_hz = params.rate_hz
        self._pid = PidFilter(params.kp, params.ki, params.kd, 1.0 / params.rate_hz, params.i_clamp)
        # read every cycle: kept as plain attributes
        self._wheelbase, self._max_steer, self._threshold = vehicle.wheelbase, vehicle.max_steer, params.threshold
        self._k_us = vehicle.understeer_gradient if params.understeer else 0.0
        self.reset()

    def reset(self, steer: float = 0.0) -> None:
        """Explicit state: the filter and the previous steering; ``steer`` for a bumpless start."""
        self._pid.reset(steer)
        self._steer = steer
        self.last_target: tuple[float, float] | None = None

    @property
    def last_steer(self) -> float:
        return self._steer

    def steer_for(self, path: np.ndarray, v: float, shift_x: float = 0.0, checked: bool = False,
                  pose: tuple[float, float, float] | None = None, spacing: float | None = None) -> float:
        """One cycle on a path (near to far) at speed v [m/s]; raises PathError.

        The path is in the vehicle frame, or in the world frame with ``pose`` (x, y, yaw of the
        rear axle). ``shift_x`` [m]: how far the car has driven since the path was measured;
        ``checked``: the path comes from the HD map, whose waypoints were validated when it was
        built; ``spacing`` [m]: the points' spacing along the path from the rear axle on, if known
        (the target search then starts near ld)."""
        if not math.isfinite(v):
            raise ObservationError(f"speed is not finite: {v}")
        if not checked:
            path = check_path(path)
        if pose is None:
            return self._cycle(path, 0, len(path), v, 1.0, 0.0, shift_x, 0.0, spacing or 0.0)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return self._cycle(path, 0, len(path), v, c, s, pose[0], pose[1], spacing or 0.0)

    def _cycle(self, rows, lo: int, hi: int, v: float, c: float, s: float, ox: float, oy: float,
               spacing: float) -> float:
        """``steer_for`` on the checked path rows[lo:hi], read from (ox, oy) and rotated by the yaw
        (c = cos, s = sin); positional, as it runs every cycle."""
        ld = lookahead_distance(v if v > 0.0 else 0.0)  # (conditionals: min / max calls cost here)
        start = int(ld / spacing) - 3 if spacing else 0
        tx, ty = _target(rows, lo, hi, ld, c, s, ox, oy, start)  # geometry.target_point's scan
        if tx <= 0.0:
            raise PathError("the target point is behind the rear axle")
        self.last_target = (tx, ty)
        raw = pure_pursuit_angle(tx, ty, self._wheelbase)
        # the understeer for the arc's curvature 2 sin(alpha) / ld = 2 ty / ld^2, at v^2 * kappa
        raw += self._k_us * v * v * 2.0 * ty / (tx * tx + ty * ty)
        limited = rate_compensate(self._pid(raw), self._steer, self._threshold)
        lim = self._max_steer
        self._steer = lim if limited > lim else -lim if limited < -lim else limited
        return self._steer


class PurePursuitVision(PurePursuit):
    """``pp-vision``: Pure pursuit on the lane pipeline's vision path."""

    name = "pp-vision"
    needs = frozenset({"camera"})

    def command(self, obs: Observation) -> SteeringCommand:
        check_motion(obs)
        lanes = obs.lanes
        if lanes is None:
            raise ObservationError("no lane measurement yet")
        if lanes.stamp is not None and obs.t - lanes.stamp > self.p.max_lane_age:
            raise ObservationError(f"lane measurement is stale ({obs.t - lanes.stamp:.2f} s old)")
        if lanes.path is None:
            return SteeringCommand(None, source=self.name, reason="no vision path")
        moved = obs.speed * max(obs.t - lanes.stamp, 0.0) if lanes.stamp is not None else 0.0
        # the lane pipeline's path: 31 finite points at increasing x, by construction
        path = lanes.path
        return SteeringCommand(self._cycle(path, 0, len(path), obs.speed, 1.0, 0.0, moved, 0.0, 0.0), self.name)


class PurePursuitGps(PurePursuit):
    """``pp-gps``: Pure pursuit on the HD map's 30-point global path in the vehicle frame."""

    name = "pp-gps"
    needs = frozenset({"gnss", "imu"})

    def __init__(self, vehicle: VehicleParams, scenario: Scenario, params: PurePursuitParams = PP_GPS,
                 localization: LocalizationParams | None = None):
        self.client = GpsPathClient(scenario.hdmap, vehicle.gnss_x, scenario.utm_zone, localization)
        super().__init__(vehicle, params)

    def reset(self, steer: float = 0.0) -> None:
        super().reset(steer)
        self.client.reset()

    def command(self, obs: Observation) -> SteeringCommand:
        pose, rows, lo = self.client.locate(obs)
        # the map path moved into the vehicle frame with the GNSS position and IMU yaw, point by point
        yaw = pose.yaw
        steer = self._cycle(rows, lo, lo + N_WAYPOINTS, pose.v, math.cos(yaw), math.sin(yaw), pose.x, pose.y, 1.0)
        return SteeringCommand(steer, self.name)


@register("pp-vision")
def _make_vision(vehicle: VehicleParams, scenario: Scenario) -> PurePursuitVision:
    return PurePursuitVision(vehicle, PP_VISION)


@register("pp-gps")
def _make_gps(vehicle: VehicleParams, scenario: Scenario) -> PurePursuitGps:
    return PurePursuitGps(vehicle, scenario)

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
from hybridtrack.trackers.geometry import (
    check_path,
    lookahead_distance,
    pure_pursuit_angle,
    target_point,
)
from hybridtrack.trackers.localization import GpsPathClient, LocalizationParams, check_motion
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
PP_VISION = PurePursuitParams(rate_hz=20.0, kp=3.0, ki=0.01, kd=0.03)
PP_GPS = PurePursuitParams(rate_hz=10.0, kp=1.5, ki=0.13, kd=0.03)


class PurePursuit:
    """The shared core: a vehicle-frame path and the speed in, a filtered steering angle out."""

    needs: frozenset[str] = frozenset()

    def __init__(self, vehicle: VehicleParams, params: PurePursuitParams):
        self.vehicle = vehicle
        self.p = params
        self.rate_hz = params.rate_hz
        self._pid = PidFilter(params.kp, params.ki, params.kd, 1.0 / params.rate_hz, params.i_clamp)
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
        ld = lookahead_distance(max(v, 0.0))
        start = max(int(ld / spacing) - 3, 0) if spacing else 0
        tx, ty = target_point(path, ld, shift_x, pose, start)
        if tx <= 0.0:
            raise PathError("the target point is behind the rear axle")
        self.last_target = (tx, ty)
        raw = pure_pursuit_angle(tx, ty, self.vehicle.wheelbase)
        if self.p.understeer:  # the arc's curvature 2 sin(alpha) / ld = 2 ty / ld^2, at v^2 * kappa
            raw += self.vehicle.understeer_gradient * v * v * 2.0 * ty / (tx * tx + ty * ty)
        filtered = self._pid(raw)
        limited = rate_compensate(filtered, self._steer, self.p.threshold)
        lim = self.vehicle.max_steer
        self._steer = min(max(limited, -lim), lim)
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
        return SteeringCommand(self.steer_for(lanes.path, obs.speed, moved, checked=True), source=self.name)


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
        pose, path = self.client.locate(obs)
        # the map path moved into the vehicle frame with the GNSS position and IMU yaw, point by point
        steer = self.steer_for(path, pose.v, checked=True, pose=(pose.x, pose.y, pose.yaw), spacing=1.0)
        return SteeringCommand(steer, source=self.name)


@register("pp-vision")
def _make_vision(vehicle: VehicleParams, scenario: Scenario) -> PurePursuitVision:
    return PurePursuitVision(vehicle, PP_VISION)


@register("pp-gps")
def _make_gps(vehicle: VehicleParams, scenario: Scenario) -> PurePursuitGps:
    return PurePursuitGps(vehicle, scenario)

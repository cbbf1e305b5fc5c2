"""The modified Pure pursuit (paper section III-C): on the vision path (``pp-vision``) and on the
HD-map path moved into the vehicle frame with GNSS and IMU (``pp-gps``).

One cycle: look-ahead ld(v) -> target point interpolated between the two path points that
bracket ld -> delta = atan(2 L sin(alpha) / ld) -> PID-based filter with anti-windup -> the
steering-rate compensation of Algorithm 2 -> the angle limit. See docs/trackers.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hybridtrack.errors import ObservationError, PathError
from hybridtrack.trackers.base import Observation, SteeringCommand, check_call, nearest_index, require_map
from hybridtrack.trackers.filters import PidFilter, rate_compensate
from hybridtrack.trackers.geometry import _target, lookahead_distance, pure_pursuit_angle
from hybridtrack.trackers.localization import N_WAYPOINTS, LocalizationParams, MapFollower, check_motion
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020, VehicleParams

if TYPE_CHECKING:
    from hybridtrack.maps.hdmap import HDMap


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
SETTLED = 30.0  # [s] a filter held on one raw angle this long has settled on it (1 / kp <= 0.7 s): a longer dt counts
# as this long (a dt of 10^6 s would otherwise take 10^7 steps)


class PurePursuit:
    """Pure pursuit, path-agnostic: a path, a pose and a speed in, a filtered steering angle out.

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Wheelbase, steering limit and understeer gradient (None: the Ioniq of SPEC section 2).
    params : PurePursuitParams, optional
        Filter gains and rate (None: the tuned ``PP_VISION``).

    Examples
    --------
    >>> import numpy as np
    >>> pp = PurePursuit()
    >>> path = np.column_stack([np.arange(0.0, 40.0), np.full(40, 1.0)])  # a line 1 m to the left
    >>> cmd = pp.steer(path, (0.0, 0.0, 0.0), 10.0)
    >>> cmd.steer > 0.0, cmd.source
    (True, 'pure-pursuit')
    """

    name = "pure-pursuit"
    needs: frozenset[str] = frozenset()

    def __init__(self, vehicle: VehicleParams | None = None, params: PurePursuitParams | None = None):
        self.vehicle = vehicle = vehicle if vehicle is not None else IONIQ_ELECTRIC_2020
        self.p = params = params if params is not None else PP_VISION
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

    def steer(self, path, pose=(0.0, 0.0, 0.0), speed: float = 0.0, dt: float | None = None) -> SteeringCommand:
        """One cycle.

        Parameters
        ----------
        path : (N, 2) array_like
            Points ordered along the path [m]; read from the point nearest to the rear axle on
            (a path that starts behind the car is windowed, not refused).
        pose : (x, y, yaw)
            The rear axle in the path's frame [m, m, rad]; (0, 0, 0) for a vehicle-frame path.
        speed : float
            [m/s]
        dt : float, optional
            [s] since the previous call (None: 1 / ``rate_hz``); the filter and the rate limit use it
            (a dt longer than the filter's period is integrated in steps of at most that period, over
            at most ``SETTLED``).

        Raises
        ------
        PathError
            A path that is not (N, 2) numbers, has fewer than two points, NaN or repeated points,
            or ends behind the rear axle.
        ObservationError
            A pose, speed or dt that is not a finite number (speed beyond +-100 m/s, dt <= 0).
        """
        path, x, y, yaw, speed, dt = check_call(path, pose, speed, dt)
        lo = min(nearest_index(path, x, y, yaw), len(path) - 2)  # (the scan needs a segment)
        steer = self._cycle(path, lo, len(path), speed, math.cos(yaw), math.sin(yaw), x, y, 0.0, dt)
        if not math.isfinite(steer):
            raise ObservationError(f"no finite steering for speed {speed} and pose {(x, y, yaw)}")
        return SteeringCommand(steer, self.name)

    def steer_window(self, rows: np.ndarray, lo: int, hi: int, x: float, y: float, yaw: float, v: float,
                     spacing: float = 0.0, ld: float | None = None) -> float:
        """One cycle on rows[lo:hi] of a path already checked (the HD map's waypoints, the lane
        pipeline's 31 points), for a rear axle at (x, y, yaw), without checks: the fast path.
        ``spacing`` [m]: the points' spacing from the rear axle on, if known (0: unknown); ``ld``
        [m]: the look-ahead (None: the paper's ld(v))."""
        return self._cycle(rows, lo, hi, v, math.cos(yaw), math.sin(yaw), x, y, spacing, None, ld)

    def _cycle(self, rows, lo: int, hi: int, v: float, c: float, s: float, ox: float, oy: float,
               spacing: float, dt: float | None = None, ld: float | None = None) -> float:
        """One cycle on the checked path rows[lo:hi], read from (ox, oy) and rotated by the yaw
        (c = cos, s = sin); positional, as it runs every cycle. ``spacing`` [m]: the points'
        spacing along the path from the rear axle on, if known (the target search then starts
        near ld). ``ld`` [m]: the look-ahead (None: the paper's ld(v))."""
        if ld is None:
            ld = lookahead_distance(v if v > 0.0 else 0.0)  # (conditionals: min / max calls cost here)
        start = int(ld / spacing) - 3 if spacing else 0
        tx, ty = _target(rows, lo, hi, ld, c, s, ox, oy, start)  # geometry.target_point's scan
        if tx <= 0.0:
            raise PathError("the target point is behind the rear axle")
        raw = pure_pursuit_angle(tx, ty, self._wheelbase)
        # the understeer for the arc's curvature 2 sin(alpha) / ld = 2 ty / ld^2, at v^2 * kappa
        raw += self._k_us * v * v * 2.0 * ty / (tx * tx + ty * ty)
        if dt is None:
            limited = rate_compensate(self._pid(raw), self._steer, self._threshold)
        else:  # the filter in steps no longer than its period (stable at any dt), the raw angle held
            held = dt if dt < SETTLED else SETTLED
            n = max(1, math.ceil(held * self.rate_hz - 1e-9))
            for _ in range(n):
                filtered = self._pid(raw, held / n)
            limited = rate_compensate(filtered, self._steer, self.p.max_rate * dt)
        lim = self._max_steer
        self._steer = lim if limited > lim else -lim if limited < -lim else limited
        return self._steer


class PurePursuitVision(PurePursuit):
    """``pp-vision``: Pure pursuit on the lane pipeline's vision path (``obs.lanes``).

    Examples
    --------
    >>> from hybridtrack.trackers import Observation
    >>> cmd = PurePursuitVision(IONIQ_ELECTRIC_2020).command(Observation(t=0.0, speed=5.0))
    Traceback (most recent call last):
    ...
    hybridtrack.errors.ObservationError: no lane measurement yet
    """

    name = "pp-vision"
    needs = frozenset({"camera"})
    motion = (0.0, 0.0, 0.0)  # (dx [m], dy [m], dyaw [rad]) the car moves in its own frame over the steering's
    # dead time beyond the vehicle's: steer from there (an observer that measures it sets it: observer/actuator.py)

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
        path = lanes.path  # the lane pipeline's 31 points at increasing x (checked cheaply: any source may send it)
        if path.ndim != 2 or len(path) < 2 or path.shape[1] != 2 or not np.isfinite(path).all():
            raise PathError(f"the vision path must be (N >= 2, 2) finite points, got shape {path.shape}")
        dx, dy, dyaw = self.motion  # read the path from where the car is when the command takes effect
        c, s = (1.0, 0.0) if dyaw == 0.0 else (math.cos(dyaw), math.sin(dyaw))
        ox, oy = moved + dx, dy
        ld = self._lookahead(obs, path, 0, len(path), ox, oy)
        return SteeringCommand(self._cycle(path, 0, len(path), obs.speed, c, s, ox, oy, 0.0, None, ld), self.name)

    def _lookahead(self, obs: Observation, rows, lo: int, hi: int, ox: float, oy: float) -> float | None:
        """The look-ahead of this cycle [m] on the path rows[lo:hi] read from (ox, oy); None: the
        paper's ld(v) (``pp-plus`` adapts it)."""
        return None


class PurePursuitGps(MapFollower, PurePursuit):
    """``pp-gps``: Pure pursuit on the HD map's 30-point global path in the vehicle frame.

    Examples
    --------
    >>> from hybridtrack.maps import build_scenario
    >>> road = build_scenario({"name": "r", "origin": {"lat": 35.7, "lon": 128.45, "heading_deg": 0},
    ...     "lanes": {"width": 3.5, "same_direction": 1, "opposing": 1, "ego": 1},
    ...     "road": [{"type": "straight", "length": 100}], "speed": [{"from": 0, "kmh": 30}]})
    >>> PurePursuitGps(IONIQ_ELECTRIC_2020, road.hdmap).rate_hz
    10.0
    """

    name = "pp-gps"
    needs = frozenset({"gnss", "imu"})

    def __init__(self, vehicle: VehicleParams, hdmap: HDMap, params: PurePursuitParams | None = None,
                 localization: LocalizationParams | None = None):
        self._follow(require_map(hdmap, self.name), vehicle, localization)
        super().__init__(vehicle, params if params is not None else PP_GPS)

    def command(self, obs: Observation) -> SteeringCommand:
        pose, rows, lo = self.client.locate(obs)
        # the map path moved into the vehicle frame with the GNSS position and IMU yaw, point by point
        yaw, hi = pose.yaw, lo + N_WAYPOINTS
        ld = self._lookahead(pose, rows, lo, hi, pose.x, pose.y)
        steer = self._cycle(rows, lo, hi, pose.v, math.cos(yaw), math.sin(yaw), pose.x, pose.y, 1.0, None, ld)
        return SteeringCommand(steer, self.name)

    def _lookahead(self, pose, rows, lo: int, hi: int, ox: float, oy: float) -> float | None:
        """As ``PurePursuitVision._lookahead``, with the pose (x, y, yaw, v) located on the map."""
        return None


def make_pp_vision(vehicle: VehicleParams, hdmap: HDMap | None = None, params: PurePursuitParams | None = None
                   ) -> PurePursuitVision:
    """The ``pp-vision`` factory (it needs no map)."""
    return PurePursuitVision(vehicle, params)


def make_pp_gps(vehicle: VehicleParams, hdmap: HDMap, params: PurePursuitParams | None = None,
                localization: LocalizationParams | None = None) -> PurePursuitGps:
    return PurePursuitGps(vehicle, hdmap, params, localization)

"""The modified Stanley controller on the GPS path (``stanley-gps``, paper section III-C, eq. 3-4).

    delta = k1 * psi_e + k2 * atan(k * e / (ks + v))

psi_e = path yaw - vehicle yaw (wrapped); e = signed cross-track error of the front axle,
positive when the front axle is right of the path (so both terms steer back towards it). The
map's 30 points are resampled every 0.1 m with a cubic spline, with the yaw at every point; the
nearest point is found by search (first among the 30 map points, then among the 0.1 m samples
of the two segments beside it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hybridtrack.trackers.base import Observation, SteeringCommand, check_call, nearest_index, require_map
from hybridtrack.trackers.localization import N_WAYPOINTS, LocalizationParams, MapFollower
from hybridtrack.trackers.spline import is_even, nearest_sample, resample
from hybridtrack.units import wrap_angle
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020, VehicleParams

if TYPE_CHECKING:
    from hybridtrack.maps.hdmap import HDMap


@dataclass(frozen=True)
class StanleyParams:
    rate_hz: float = 10.0  # [Hz]
    k: float = 0.4  # [1/s] cross-track gain (authors' code)
    ks: float = 0.03  # [m/s] softening of low speeds (authors' code)
    k1: float = 0.35  # [-] weight of the heading term
    k2: float = 0.35  # [-] weight of the cross-track term
    step: float = 0.1  # [m] resampling of the map points


STANLEY = StanleyParams(k=1.5, k1=1.0, k2=1.0)  # tuned: tools/tune_trackers.py, docs/trackers.md


def stanley_angle(psi_e: float, e: float, v: float, p: StanleyParams) -> float:
    return p.k1 * psi_e + p.k2 * math.atan(p.k * e / (p.ks + max(v, 0.0)))


def nearest_on_spline(points: np.ndarray, x: float, y: float, step: float = 0.1):
    """(x, y, yaw) of the sample of the 0.1 m cubic-spline resampling of ``points`` nearest to (x, y)
    (evenly spaced points, as the HD map's: ``spline.nearest_sample``; others: the general spline)."""
    if is_even(points):
        return nearest_sample(points, x, y, step)
    samples, yaw = resample(points, step)
    i = int(np.argmin((samples[:, 0] - x) ** 2 + (samples[:, 1] - y) ** 2))
    return float(samples[i, 0]), float(samples[i, 1]), float(yaw[i])


class Stanley:
    """Stanley, path-agnostic (paper equations 3-4): a path, a pose and a speed in, a steering
    angle out (no filter: ``dt`` changes nothing).

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Wheelbase and steering limit (None: the Ioniq of SPEC section 2).
    params : StanleyParams, optional
        Gains (None: the tuned ``STANLEY``).

    Examples
    --------
    >>> import numpy as np
    >>> st = Stanley()
    >>> path = np.column_stack([np.arange(-10.0, 30.0), np.full(40, 0.5)])  # starts behind the car
    >>> cmd = st.steer(path, (0.0, 0.0, 0.0), 5.0)
    >>> cmd.steer > 0.0, cmd.source
    (True, 'stanley')
    """

    name = "stanley"
    needs: frozenset[str] = frozenset()

    def __init__(self, vehicle: VehicleParams | None = None, params: StanleyParams | None = None):
        self.vehicle = vehicle = vehicle if vehicle is not None else IONIQ_ELECTRIC_2020
        self.p = params if params is not None else STANLEY
        self.rate_hz = self.p.rate_hz
        self._wheelbase, self._max_steer = vehicle.wheelbase, vehicle.max_steer  # read every cycle
        self.reset()

    def reset(self, steer: float = 0.0) -> None:
        self._steer = steer

    def steer(self, path, pose=(0.0, 0.0, 0.0), speed: float = 0.0, dt: float | None = None) -> SteeringCommand:
        """One cycle: ``path`` (N, 2) ordered along the path, ``pose`` (x, y, yaw) of the rear axle in
        its frame, ``speed`` [m/s]; ``dt`` is accepted for the common interface (no filter). The
        path is read around the point nearest to the rear axle (10 points behind it to 50 ahead,
        resampled every ``params.step``), so a path that starts behind the car is windowed.
        PathError (also for a path that ends behind the car) / ObservationError on bad input."""
        path, x, y, yaw, speed, dt = check_call(path, pose, speed, dt)
        i = nearest_index(path, x, y, yaw)
        # the spline near the car: from 10 points behind the nearest to 50 ahead (a long path would
        # cost a solve of its whole length every call)
        return SteeringCommand(self._steer_at(path[max(i - 10, 0) : i + 50], x, y, yaw, speed, None), self.name)

    def steer_window(self, rows: np.ndarray, lo: int, hi: int, x: float, y: float, yaw: float, v: float) -> float:
        """One cycle on the evenly spaced rows[lo:hi] (the HD map's validated waypoints, from the
        rear axle's on), without checks: the GPS trackers' fast path."""
        return self._steer_at(rows, x, y, yaw, v, (lo, hi))

    def _steer_at(self, path: np.ndarray, x: float, y: float, yaw: float, v: float,
                  window: tuple[int, int] | None) -> float:
        fx = x + self._wheelbase * math.cos(yaw)
        fy = y + self._wheelbase * math.sin(yaw)
        if window is not None:  # the map path starts at the rear axle's waypoint: the front axle is about L further on
            lo, hi = window
            px, py, path_yaw = nearest_sample(path, fx, fy, self.p.step, round(self._wheelbase), lo, hi - lo)
        else:
            px, py, path_yaw = nearest_on_spline(path, fx, fy, self.p.step)
        # e > 0: the front axle is right of the path
        e = -(fx - px) * -math.sin(path_yaw) - (fy - py) * math.cos(path_yaw)
        delta = stanley_angle(wrap_angle(path_yaw - yaw), e, v, self.p)
        lim = self._max_steer
        self._steer = lim if delta > lim else -lim if delta < -lim else delta
        return self._steer


class StanleyGps(MapFollower, Stanley):
    """``stanley-gps``: Stanley on the HD map's path, located with GNSS and IMU.

    Examples
    --------
    >>> StanleyGps(IONIQ_ELECTRIC_2020, None)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    hybridtrack.errors.HybridtrackError: stanley-gps needs an HDMap (hybridtrack.maps.HDMap), got NoneType; ...
    """

    name = "stanley-gps"
    needs = frozenset({"gnss", "imu"})

    def __init__(self, vehicle: VehicleParams, hdmap: HDMap, params: StanleyParams | None = None,
                 localization: LocalizationParams | None = None):
        self._follow(require_map(hdmap, self.name), vehicle, localization)
        super().__init__(vehicle, params)

    def command(self, obs: Observation) -> SteeringCommand:
        pose, rows, lo = self.client.locate(obs)  # map waypoints: evenly spaced along the route
        return SteeringCommand(self._steer_at(rows, pose.x, pose.y, pose.yaw, pose.v, (lo, lo + N_WAYPOINTS)),
                               self.name)


def make_stanley_gps(vehicle: VehicleParams, hdmap: HDMap, params: StanleyParams | None = None,
                     localization: LocalizationParams | None = None) -> StanleyGps:
    return StanleyGps(vehicle, hdmap, params, localization)

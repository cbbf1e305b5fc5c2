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

import numpy as np

from hybridtrack.errors import ObservationError
from hybridtrack.maps.scenario import Scenario
from hybridtrack.trackers.base import Observation, SteeringCommand, register
from hybridtrack.trackers.geometry import check_path
from hybridtrack.trackers.localization import N_WAYPOINTS, GpsPathClient, LocalizationParams
from hybridtrack.trackers.spline import is_even, nearest_sample, resample
from hybridtrack.units import wrap_angle
from hybridtrack.vehicle.params import VehicleParams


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


class StanleyGps:
    name = "stanley-gps"
    needs = frozenset({"gnss", "imu"})

    def __init__(self, vehicle: VehicleParams, scenario: Scenario, params: StanleyParams = STANLEY,
                 localization: LocalizationParams | None = None):
        self.vehicle = vehicle
        self.client = GpsPathClient(scenario.hdmap, vehicle.gnss_x, scenario.utm_zone, localization)
        self.p = params
        self.rate_hz = params.rate_hz
        self._wheelbase, self._max_steer = vehicle.wheelbase, vehicle.max_steer  # read every cycle
        self.reset()

    def reset(self, steer: float = 0.0) -> None:
        self._steer = steer
        self.client.reset()

    @property
    def last_steer(self) -> float:
        return self._steer

    def steer_for(self, path: np.ndarray, x: float, y: float, yaw: float, v: float, even: bool | None = None,
                  window: tuple[int, int] | None = None) -> float:
        """One cycle on a UTM path for a rear axle at (x, y) with ``yaw`` at speed v.

        ``even``: the path's points are evenly spaced, as the HD map's validated waypoints are
        (then the path is not checked again); None: check the path and its spacing. ``window``
        (lo, hi), with ``even``: the path is path[lo:hi]."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw) and math.isfinite(v)):
            raise ObservationError(f"pose or speed is not finite: {(x, y, yaw, v)}")
        if even is None:
            path = check_path(path)
        fx = x + self._wheelbase * math.cos(yaw)
        fy = y + self._wheelbase * math.sin(yaw)
        if even:  # the map path starts at the rear axle's waypoint: the front axle is about L further on
            lo, hi = window or (0, len(path))
            px, py, path_yaw = nearest_sample(path, fx, fy, self.p.step, round(self._wheelbase), lo, hi - lo)
        else:
            px, py, path_yaw = nearest_on_spline(path, fx, fy, self.p.step)
        # e > 0: the front axle is right of the path
        e = -(fx - px) * -math.sin(path_yaw) - (fy - py) * math.cos(path_yaw)
        delta = stanley_angle(wrap_angle(path_yaw - yaw), e, v, self.p)
        lim = self._max_steer
        self._steer = lim if delta > lim else -lim if delta < -lim else delta
        return self._steer

    def command(self, obs: Observation) -> SteeringCommand:
        pose, rows, lo = self.client.locate(obs)  # map waypoints: evenly spaced along the route
        steer = self.steer_for(rows, pose.x, pose.y, pose.yaw, pose.v, even=True, window=(lo, lo + N_WAYPOINTS))
        return SteeringCommand(steer, self.name)


@register("stanley-gps")
def _make(vehicle: VehicleParams, scenario: Scenario) -> StanleyGps:
    return StanleyGps(vehicle, scenario)

"""SimResult: everything a run produced, as arrays, so metrics are pure functions of it."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from hybridtrack.maps.scenario import Scenario
from hybridtrack.vehicle.params import VehicleParams


class SafeState(IntEnum):
    """The simulator's safe state (SPEC section 7): a tracker steers; no command, the last steering
    is held; still none after the hold time, a minimal-risk stop in lane; standing still."""

    TRACKING = 0
    HOLD = 1
    MINIMAL_RISK_STOP = 2
    STOPPED = 3

    @property
    def label(self) -> str:  # as in the JSON and the failure reasons
        return self.name.lower()


SAFE_STATES = tuple(s.label for s in SafeState)  # ("tracking", "hold", "minimal_risk_stop", "stopped")


@dataclass
class ShadowTrace:
    """Commands a tracker computed in shadow mode (it did not drive)."""

    t: np.ndarray  # [s]
    s: np.ndarray  # [m] station of the vehicle then
    steer: np.ndarray  # [rad], NaN where it gave no command
    reference: np.ndarray  # [rad] the command the driving tracker sent in the same cycle


@dataclass
class LaneTrace:
    """The lane pipeline's output for every camera frame of a run (SPEC section 5)."""

    t: np.ndarray  # [s] when the result reached the trackers
    stamp: np.ndarray  # [s] exposure time of the frame
    reliability: np.ndarray  # (int) lane reliability 0/1
    offset: np.ndarray  # [m] lateral offset of the vision path at the vehicle, NaN without a path
    source: list[str]  # "both", "left", "right", "none"
    present: np.ndarray  # (N, 4) bool per lane label 1..4
    degree: np.ndarray  # (N, 4) chosen degree, 0 when absent
    variance: np.ndarray  # (N, 4) [m^2] held-out residual variance, NaN when absent
    pixels: np.ndarray  # (N, 4)
    path: np.ndarray  # (N, 31, 2) [m] vision path in the vehicle frame, NaN without one
    dropped: int = 0  # camera frames that never arrived

    @staticmethod
    def collect(results, arrivals, dropped: int) -> LaneTrace:
        n = len(results)
        path = np.full((n, 31, 2), np.nan)
        for i, r in enumerate(results):
            if r.path is not None:
                path[i] = r.path
        return LaneTrace(
            t=np.asarray(arrivals, dtype=float),
            stamp=np.array([r.stamp for r in results], dtype=float),
            reliability=np.array([r.lane_reliability for r in results], dtype=int),
            offset=np.array([np.nan if r.offset_at_vehicle is None else r.offset_at_vehicle for r in results]),
            source=[r.source for r in results],
            present=np.array([[lane.present for lane in r.lanes] for r in results], dtype=bool).reshape(n, 4),
            degree=np.array([[lane.degree or 0 for lane in r.lanes] for r in results], dtype=int).reshape(n, 4),
            variance=np.array([[np.nan if lane.variance is None else lane.variance for lane in r.lanes]
                               for r in results], dtype=float).reshape(n, 4),
            pixels=np.array([[lane.pixels for lane in r.lanes] for r in results], dtype=int).reshape(n, 4),
            path=path, dropped=dropped)


@dataclass
class SimResult:
    scenario: Scenario
    vehicle: VehicleParams
    tracker: str
    seed: int
    perception: str
    # per vehicle tick (100 Hz)
    t: np.ndarray  # [s]
    x: np.ndarray  # [m] rear axle, UTM east
    y: np.ndarray  # [m] rear axle, UTM north
    yaw: np.ndarray  # [rad]
    v: np.ndarray  # [m/s]
    steer: np.ndarray  # [rad] road-wheel angle (actual)
    steer_cmd: np.ndarray  # [rad] last command sent (road wheel)
    yaw_rate: np.ndarray  # [rad/s]
    slip: np.ndarray  # [rad]
    accel: np.ndarray  # [m/s^2] longitudinal command
    s: np.ndarray  # [m] station of the rear axle on the ideal path
    lateral: np.ndarray  # [m] signed offset of the rear axle from the ideal path (+ = left)
    path_yaw: np.ndarray  # [rad] ideal-path yaw at the matched point
    active: np.ndarray  # (int) index into active_names: who steered at that tick
    active_names: list[str]
    safe_state: np.ndarray  # (int) a SafeState per tick
    gnss_quality: np.ndarray  # (int) GGA quality of the latest fix received, -1 before any
    gnss_hdop: np.ndarray  # [-] HDOP of the latest fix, NaN before any
    nmea_rejected: int = 0  # malformed / checksum-failing lines skipped
    # per control cycle of the driving tracker
    control_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    control_us: np.ndarray = field(default_factory=lambda: np.zeros(0))  # compute time of a command
    shadows: dict[str, ShadowTrace] = field(default_factory=dict)
    # outcome
    success: bool = True
    failed_at_m: float | None = None  # station where success was lost
    failure_reason: str | None = None
    finish_m: float = 0.0  # station where the run counts as complete
    lanes: LaneTrace | None = None  # the lane pipeline over time, when the camera ran
    extras: dict = field(default_factory=dict)  # further per-run records (switch log ...)

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

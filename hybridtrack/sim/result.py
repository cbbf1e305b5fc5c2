"""SimResult: everything a run produced, as arrays, so metrics are pure functions of it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hybridtrack.maps.scenario import Scenario
from hybridtrack.vehicle.params import VehicleParams

SAFE_STATES = ("tracking", "hold", "minimal_risk_stop", "stopped")


@dataclass
class ShadowTrace:
    """Commands a tracker computed in shadow mode (it did not drive)."""

    t: np.ndarray  # [s]
    s: np.ndarray  # [m] station of the vehicle then
    steer: np.ndarray  # [rad], NaN where it gave no command
    reference: np.ndarray  # [rad] the command the driving tracker sent in the same cycle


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
    safe_state: np.ndarray  # (int) index into SAFE_STATES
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
    extras: dict = field(default_factory=dict)  # per-issue additions (lane diagnostics, switches ...)

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

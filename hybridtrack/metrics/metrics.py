"""Metrics of one run (SPEC section 9), each a pure function of a SimResult.

The paper's RMSE(lateral) and RMSE(longitudinal) are the RMS of the north and east components
of (driven point - nearest ideal point); distance is the mean Euclidean distance to the ideal
path. The driven point is the rear-axle centre (the vehicle-frame origin). Steering is the
road-wheel angle; RMSE(steer) compares the run's commands with the reference driver's at the
same station. Angles are reported in degrees, at this edge only.
"""

from __future__ import annotations

import math

import numpy as np

from hybridtrack.sim.result import ShadowTrace, SimResult
from hybridtrack.units import deg, wrap_angle

# metrics that do not apply to a failed run (the paper's "-"): null there
TRACKING_KEYS = (
    "rmse_lateral_m", "rmse_longitudinal_m", "distance_m", "rmse_yaw_deg", "rmse_steer_deg",
    "max_cross_track_m", "rms_cross_track_m", "peak_lat_accel_mps2", "rms_lat_jerk_mps3",
    "steer_rate_rms_deg_s",
)
METRIC_KEYS = (
    "scenario", "tracker", "seed", "success", *TRACKING_KEYS, "switches", "step_time_us_median",
    "rmse_steer_shadow_deg", "failed_at_m",
)


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a)))) if len(a) else float("nan")


def error_components(r: SimResult) -> tuple[np.ndarray, np.ndarray]:
    """(north, east) components [m] of driven minus nearest ideal point, per tick."""
    return r.lateral * np.cos(r.path_yaw), -r.lateral * np.sin(r.path_yaw)


def rmse_lateral(r: SimResult) -> float:
    return _rms(error_components(r)[0])


def rmse_longitudinal(r: SimResult) -> float:
    return _rms(error_components(r)[1])


def mean_distance(r: SimResult) -> float:
    return float(np.mean(np.abs(r.lateral)))


def rmse_yaw_deg(r: SimResult) -> float:
    return deg(_rms(wrap_angle(r.yaw - r.path_yaw)))


def max_cross_track(r: SimResult) -> float:
    return float(np.max(np.abs(r.lateral)))


def rms_cross_track(r: SimResult) -> float:
    return _rms(r.lateral)


def lateral_accel(r: SimResult) -> np.ndarray:
    """a_y = v (yaw rate + slip rate) [m/s^2], per tick."""
    return r.v * (r.yaw_rate + np.gradient(r.slip, r.dt))


def peak_lat_accel(r: SimResult) -> float:
    return float(np.max(np.abs(lateral_accel(r))))


def rms_lat_jerk(r: SimResult) -> float:
    return _rms(np.gradient(lateral_accel(r), r.dt))


def steer_rate_rms_deg(r: SimResult) -> float:
    return deg(_rms(np.gradient(r.steer, r.dt)))


def switches(r: SimResult) -> int:
    """How often the tracker in control changed (ticks in a safe state are skipped)."""
    a = r.active[r.active >= 0]
    return int(np.count_nonzero(np.diff(a))) if len(a) > 1 else 0


def max_switch_jump_deg(r: SimResult, window: float = 0.5) -> float | None:
    """The largest change of the steering command from one tick to the next [deg], at a switch of
    the tracker in control or within ``window`` seconds after it (so a blend that spreads the
    change counts by its largest step, not as no jump at all)."""
    a = r.active
    switch = np.flatnonzero((a[1:] != a[:-1]) & (a[1:] >= 0) & (a[:-1] >= 0)) + 1
    if not len(switch):
        return None
    step = np.abs(np.diff(r.steer_cmd, prepend=r.steer_cmd[0]))  # step[k] = |cmd[k] - cmd[k-1]|
    n = max(1, round(window / r.dt)) if r.dt else 1
    near = np.zeros(len(a), dtype=bool)
    for k in switch:
        near[k : k + n] = True
    return deg(float(step[near].max()))


def rmse_steer_deg(r: SimResult, ref_s: np.ndarray, ref_steer: np.ndarray) -> float:
    """RMS of (command - the reference driver's command at the same station) [deg]."""
    order = np.argsort(ref_s, kind="stable")
    ref = np.interp(r.s, ref_s[order], ref_steer[order])
    return deg(_rms(r.steer_cmd - ref))


def rmse_steer_shadow_deg(trace: ShadowTrace) -> float | None:
    """RMS of a shadow tracker's commands against the driving reference's [deg]; None if it never commanded."""
    ok = np.isfinite(trace.steer)
    if not ok.any():
        return None
    return deg(_rms(trace.steer[ok] - trace.reference[ok]))


def _finite(v):
    return v if v is None or (isinstance(v, float) and math.isfinite(v)) or isinstance(v, int) else None


def summarize(r: SimResult, reference: SimResult | None = None, shadow: ShadowTrace | None = None) -> dict:
    """The JSON object of one run (SPEC section 10): every key, null where it does not apply.

    ``reference``: the reference driver's run on the same scenario and seed, or anything with its
    ``s`` and ``steer_cmd`` (for RMSE(steer));
    ``shadow``: this tracker's trace from that run in shadow mode.
    """
    out: dict = {"scenario": r.scenario.name, "tracker": r.tracker, "seed": r.seed, "success": bool(r.success)}
    if r.success:
        out.update({
            "rmse_lateral_m": rmse_lateral(r),
            "rmse_longitudinal_m": rmse_longitudinal(r),
            "distance_m": mean_distance(r),
            "rmse_yaw_deg": rmse_yaw_deg(r),
            "rmse_steer_deg": rmse_steer_deg(r, reference.s, reference.steer_cmd) if reference is not None else None,
            "max_cross_track_m": max_cross_track(r),
            "rms_cross_track_m": rms_cross_track(r),
            "peak_lat_accel_mps2": peak_lat_accel(r),
            "rms_lat_jerk_mps3": rms_lat_jerk(r),
            "steer_rate_rms_deg_s": steer_rate_rms_deg(r),
        })
    else:
        out.update({k: None for k in TRACKING_KEYS})
    out["switches"] = switches(r)
    out["max_switch_jump_deg"] = max_switch_jump_deg(r)
    out["step_time_us_median"] = float(np.median(r.control_us)) if len(r.control_us) else None
    lane_ms = r.extras.get("perception_ms") or []
    out["perception_ms_median"] = float(np.median(lane_ms)) if lane_ms else None  # per camera frame
    if r.tracker == "reference":
        out["rmse_steer_shadow_deg"] = 0.0  # the reference is its own shadow
    else:
        out["rmse_steer_shadow_deg"] = rmse_steer_shadow_deg(shadow) if shadow is not None else None
    out["failed_at_m"] = None if r.success else r.failed_at_m
    out["failure_reason"] = r.failure_reason
    out["perception"] = r.perception
    out["duration_s"] = float(r.t[-1]) if len(r.t) else 0.0
    out["completed_m"] = float(r.s[-1] - r.s[0]) if len(r.s) else 0.0
    out["nmea_rejected"] = r.nmea_rejected
    return {k: _finite(v) if isinstance(v, float) else v for k, v in out.items()}

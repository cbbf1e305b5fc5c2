"""The failure taxonomy of a campaign: where a run left its lane, what the road was there, who
was steering and what the three reliability signals said in the 2 s before; then one cause.

The causes (first rule that matches; docs/campaign.md):

| cause | rule |
|---|---|
| error | the run crashed (the exception is in the record) |
| time limit | the run did not finish in the simulator's time limit |
| safe stop | the degraded state stopped the car: no tracker had a command |
| GPS tracker on degraded GNSS | one of ``GPS_TRACKERS`` in control, GPS unreliable (Table 2) in the 2 s before |
| roundabout or intersection | the failure lies on (or within 10 m of) a stretch tagged so |
| vision path unreliable | one of ``VISION_TRACKERS`` in control, at most half of the last 2 s of frames passed eq. 7 |
| pure pursuit in a curve | one of ``PURE_PURSUITS`` in control, R < 150 m from 30 m before to 10 m after the failure |
| Stanley at speed | one of ``STANLEYS`` was in control above 50 km/h |
| other | none of the above |
"""

from __future__ import annotations

import math

import numpy as np

from hybridtrack.maps.hdmap import MARKING_NAMES, ROAD_TAGS
from hybridtrack.maps.scenario import Scenario
from hybridtrack.observer.reliability import HDOP_LIMIT
from hybridtrack.sensors.nmea import QUALITY_RTK_FIXED
from hybridtrack.sim.result import SafeState, SimResult
from hybridtrack.units import KMH_PER_MPS

WINDOW = 2.0  # [s] the signals are summarised over this long before the failure
CURVE_RADIUS = 150.0  # [m]
CURVE_KAPPA = 1e-3  # [1/m] a stretch with |kappa| above this is a curve (R < 1 km)
STANLEY_FAST = 50.0  # [km/h]
GPS_TRACKERS = frozenset({"pp-gps", "stanley-gps", "stanley-plus", "mpc-gps", "pp-plus"})  # on the map's path
VISION_TRACKERS = frozenset({"pp-vision", "pp-plus-vision"})
PURE_PURSUITS = frozenset({"pp-vision", "pp-gps", "pp-plus", "pp-plus-vision"})
STANLEYS = frozenset({"stanley-gps", "stanley-plus"})
CAUSES = ("error", "time limit", "safe stop", "GPS tracker on degraded GNSS", "roundabout or intersection",
          "vision path unreliable", "pure pursuit in a curve", "Stanley at speed", "other")


def _marking_at(sc: Scenario, s: float, side: float) -> str:
    """The marking of the ego lane's left (side +1) or right (-1) line at station s."""
    hd = sc.hdmap
    half = float(hd.lane_width[hd.index(s)]) / 2.0
    for b in hd.boundaries:
        if abs(b.offset - side * half) < 1e-6 and b.s[0] <= s <= b.s[-1]:
            k = min(int(np.searchsorted(b.s, s)), len(b.s) - 1)
            return MARKING_NAMES[int(b.marking[k])]
    return "none"


def road_at(sc: Scenario, s: float) -> dict:
    """What the map says at station s: curvature, the tightest radius over the 30 m before and
    10 m after it, the speed limit, the lateral acceleration the limit asks for there, the tags,
    the GNSS zone and the ego lane's two lines."""
    hd = sc.hdmap
    i = hd.index(s)
    kappa = float(hd.route.kappa[i])
    window = np.abs(hd.route.kappa[hd.index(s - 30.0) : hd.index(s + 10.0) + 1])
    kmax = float(window.max()) if len(window) else abs(kappa)
    v = float(hd.speed_limit[i])
    zone = sc.gnss_zone_at(s)
    return {
        "station_m": float(s),
        "curvature_1pm": kappa,
        "radius_m": 1.0 / abs(kappa) if abs(kappa) > 1e-9 else None,
        "min_radius_m": 1.0 / kmax if kmax > 1e-9 else None,
        "speed_limit_kmh": v * KMH_PER_MPS,
        "lat_accel_demand_mps2": v * v * abs(kappa),
        "tags": [t for t in ROAD_TAGS if t != "normal" and bool(hd.tags[t][i])],
        "tags_near": [t for t in ROAD_TAGS if t != "normal"
                      and bool(hd.tags[t][hd.index(s - 10.0) : hd.index(s + 10.0) + 1].any())],
        "gnss_zone": None if zone is None else {"quality": zone.quality, "hdop": zone.hdop, "drift": zone.drift,
                                                "freeze": zone.freeze},
        "marking_left": _marking_at(sc, s, 1.0),
        "marking_right": _marking_at(sc, s, -1.0),
        "lane_width_m": float(hd.lane_width[i]),
    }


def failure_fields(r: SimResult) -> dict:
    """The road at the failure and the state of the system over the ``WINDOW`` before it."""
    sc = r.scenario
    t_end = float(r.t[-1]) if len(r.t) else 0.0
    recent = r.t >= t_end - WINDOW
    gps_ok = (r.gnss_quality == QUALITY_RTK_FIXED) & (r.gnss_hdop < HDOP_LIMIT)
    complex_map = np.array([sc.hdmap.is_complex(s) for s in r.s[recent]])
    active = int(r.active[-1]) if len(r.active) else -1
    safe = SafeState(int(r.safe_state[-1])) if len(r.safe_state) else SafeState.TRACKING
    lane_frac = reach = None
    if r.lanes is not None and len(r.lanes.t):
        m = r.lanes.t >= t_end - WINDOW
        if m.any():
            lane_frac = float(np.mean(r.lanes.reliability[m]))
            far = r.lanes.path[m, -1, 0]
            reach = float(np.nanmedian(far)) if np.isfinite(far).any() else None
    v = float(r.v[-1]) if len(r.v) else 0.0
    return {
        "road": road_at(sc, float(r.failed_at_m if r.failed_at_m is not None else (r.s[-1] if len(r.s) else 0.0))),
        "speed_kmh": v * KMH_PER_MPS,
        "lateral_m": float(r.lateral[-1]) if len(r.lateral) else None,
        "in_control": r.active_names[active] if active >= 0 else safe.label,
        "safe_state": safe.label,
        "gnss_quality": int(r.gnss_quality[-1]) if len(r.gnss_quality) else None,
        "signals_2s": {
            "gps_reliable": float(np.mean(gps_ok[recent])) if recent.any() else None,
            "map_complex": float(np.mean(complex_map)) if len(complex_map) else None,
            "lane_reliable": lane_frac,
            "vision_reach_m": reach,
        },
    }


def classify(rec: dict) -> str:
    """One cause for a failed run's record (with its ``failure`` fields), by the rules above."""
    if rec.get("error"):
        return "error"
    reason = rec.get("failure_reason") or ""
    if reason.startswith("time limit"):
        return "time limit"
    if reason.startswith("stopped by the minimal-risk"):
        return "safe stop"
    f = rec.get("failure") or {}
    road, sig = f.get("road") or {}, f.get("signals_2s") or {}
    who = f.get("in_control", rec["tracker"])
    gps = sig.get("gps_reliable")
    if who in GPS_TRACKERS and gps is not None and gps < 1.0:
        return "GPS tracker on degraded GNSS"
    if {"roundabout", "intersection"} & set(road.get("tags_near") or ()):
        return "roundabout or intersection"
    lane = sig.get("lane_reliable")
    if who in VISION_TRACKERS and lane is not None and lane <= 0.5:
        return "vision path unreliable"
    radius = road.get("min_radius_m")
    if who in PURE_PURSUITS and radius is not None and radius < CURVE_RADIUS:
        return "pure pursuit in a curve"
    if who in STANLEYS and (f.get("speed_kmh") or 0.0) > STANLEY_FAST:
        return "Stanley at speed"
    return "other"


def road_curves(sc: Scenario) -> list[list[float]]:
    """[station, peak curvature, speed limit there] of every curve of a road (|kappa| > 1e-3)."""
    hd = sc.hdmap
    k = np.abs(hd.route.kappa)
    curving = k > CURVE_KAPPA
    edges = np.flatnonzero(np.diff(np.concatenate([[0], curving.astype(np.int8), [0]])))
    out = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        i = a + int(np.argmax(k[a:b]))
        out.append([float(hd.route.s[i]), float(k[i]), float(hd.speed_limit[i])])
    return out


def _finite_or_none(x):
    return x if x is None or not isinstance(x, float) or math.isfinite(x) else None


def clean(obj):
    """NaN and infinity -> None, recursively (the JSON is strict)."""
    if isinstance(obj, dict):
        return {k: clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [clean(v) for v in obj]
    return _finite_or_none(obj)


__all__ = ["CAUSES", "classify", "clean", "failure_fields", "road_at", "road_curves"]

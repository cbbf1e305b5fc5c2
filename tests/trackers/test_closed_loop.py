"""The paper's Tables 4 and 5 (Success column) and Fig. 11 behaviours, in closed loop, seed 0."""

import numpy as np
import pytest

from hybridtrack.maps.scenario import load_scenario
from hybridtrack.metrics import summarize
from hybridtrack.sensors.nmea import QUALITY_RTK_FIXED
from hybridtrack.sim import simulate

SCENES = ("straight", "slight_curve", "steep_curve", "junctions", "roundabout", "intersection", "tunnel")
TRACKERS = ("pp-vision", "pp-gps", "stanley-gps")
EXPECTED = {  # paper Tables 4 and 5
    "pp-vision": {"roundabout": False, "intersection": False, "tunnel": True},
    "pp-gps": {"roundabout": False, "intersection": True, "tunnel": False},
    "stanley-gps": {"roundabout": True, "intersection": True, "tunnel": False},
}
_CACHE: dict = {}


def runs(scene: str):
    if scene not in _CACHE:
        sc = load_scenario(scene)
        ref = simulate(sc, "reference", 0, shadows=list(TRACKERS))
        _CACHE[scene] = (ref, {t: simulate(sc, t, 0) for t in TRACKERS})
    return _CACHE[scene]


@pytest.mark.parametrize("scene", SCENES)
def test_success_column_of_the_paper(scene):
    ref, by_tracker = runs(scene)
    for tracker, r in by_tracker.items():
        expected = EXPECTED[tracker].get(scene, True)
        assert r.success is expected, f"{scene} / {tracker}: {r.failure_reason}"
        rec = summarize(r, ref, ref.shadows[tracker])
        assert rec["rmse_steer_shadow_deg"] is not None and np.isfinite(rec["rmse_steer_shadow_deg"])
        assert np.all(np.isfinite(r.steer_cmd)) and np.all(np.abs(r.steer_cmd) <= r.vehicle.max_steer)


def _at_failure(r):
    return r.s >= r.failed_at_m - 15.0  # the last 15 m before success was lost


def test_failures_come_from_the_causes_the_paper_names():
    # no lanes: pp-vision has no (or no reliable) vision path where it fails
    for scene in ("intersection", "roundabout"):
        r = runs(scene)[1]["pp-vision"]
        lanes = r.lanes
        s_frame = np.interp(lanes.stamp, r.t, r.s)
        near = (s_frame >= r.failed_at_m - 15.0) & (s_frame <= r.failed_at_m)
        assert near.any() and lanes.reliability[near].mean() < 0.5, scene
    # too long a look-ahead: pp-gps leaves the roundabout with good RTK, in its tight curves
    r = runs("roundabout")[1]["pp-gps"]
    assert np.all(r.gnss_quality[_at_failure(r) & (r.t > 0.5)] == QUALITY_RTK_FIXED)
    assert 35.0 < r.failed_at_m < 130.0  # within the entry, ring and exit
    assert r.scenario.hdmap.road_info(r.failed_at_m - 5.0).min_radius_ahead < 20.0
    # bad GNSS: in the tunnel the GPS trackers fail without RTK
    for tracker in ("pp-gps", "stanley-gps"):
        r = runs("tunnel")[1][tracker]
        zone = r.scenario.gnss_zones[0]
        assert zone.start < r.failed_at_m < zone.end + 20.0
        assert np.all(r.gnss_quality[_at_failure(r) & (r.s > zone.start + 5)] != QUALITY_RTK_FIXED)


def test_pure_pursuit_settles_on_the_straight_and_stanley_keeps_oscillating():
    by_tracker = runs("straight")[1]
    for tracker in ("pp-vision", "pp-gps"):
        r = by_tracker[tracker]
        assert np.max(np.abs(np.degrees(r.steer_cmd[r.t > 4.0]))) < 0.2  # settled within 4 s
    st = by_tracker["stanley-gps"]
    wheel = np.degrees(st.steer_cmd[st.t > 4.0]) * st.vehicle.steering_ratio
    assert np.std(wheel) > 2.0 and np.max(np.abs(wheel)) < 25.0  # oscillating, within the paper's order
    zero_crossings = np.count_nonzero(np.diff(np.sign(wheel)) != 0)
    assert zero_crossings > 10

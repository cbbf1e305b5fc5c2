import math

import numpy as np
import pytest

from hybridtrack.maps.scenario import load_scenario
from hybridtrack.metrics import METRIC_KEYS, TRACKING_KEYS, summarize
from hybridtrack.metrics import metrics as m
from hybridtrack.sim.result import ShadowTrace, SimResult
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020

SC = load_scenario("straight")


def make_result(n=1000, lateral=0.2, path_yaw=0.0, success=True, steer=None, active=None, **kw) -> SimResult:
    t = np.arange(n) * 0.01
    z = np.zeros(n)
    s = t * 10.0
    steer = np.zeros(n) if steer is None else steer
    return SimResult(
        scenario=SC, vehicle=IONIQ_ELECTRIC_2020, tracker=kw.get("tracker", "test"), seed=0, perception="oracle",
        t=t, x=s, y=z + lateral, yaw=z + path_yaw, v=z + 10.0, steer=steer, steer_cmd=steer, yaw_rate=z, slip=z,
        accel=z, s=s, lateral=z + lateral, path_yaw=z + path_yaw,
        active=np.zeros(n, dtype=int) if active is None else active, active_names=["a", "b"],
        safe_state=np.zeros(n, dtype=int), gnss_quality=np.full(n, 4), gnss_hdop=z + 0.8,
        control_t=t[::5], control_us=np.full(len(t[::5]), 12.0), success=success,
        failed_at_m=None if success else 9.0, failure_reason=None if success else "test",
    )


def test_constant_offset_gives_rms_cross_track_of_the_offset():
    r = make_result(lateral=0.2)
    assert m.rms_cross_track(r) == pytest.approx(0.2)
    assert m.max_cross_track(r) == pytest.approx(0.2)
    assert m.mean_distance(r) == pytest.approx(0.2)


@pytest.mark.parametrize(("path_yaw", "north", "east"), [(0.0, 0.2, 0.0), (math.pi / 2, 0.0, 0.2),
                                                         (math.pi / 4, 0.2 / math.sqrt(2), 0.2 / math.sqrt(2))])
def test_lateral_and_longitudinal_are_north_and_east_components(path_yaw, north, east):
    r = make_result(lateral=0.2, path_yaw=path_yaw)
    assert m.rmse_lateral(r) == pytest.approx(north, abs=1e-12)
    assert m.rmse_longitudinal(r) == pytest.approx(east, abs=1e-12)


def test_yaw_error_is_wrapped():
    r = make_result(path_yaw=math.pi - 0.01)
    r.yaw = np.full(len(r.t), -math.pi + 0.01)  # 0.02 rad apart across the +-pi seam
    assert m.rmse_yaw_deg(r) == pytest.approx(math.degrees(0.02))


def test_steer_error_against_the_reference_at_the_same_station():
    r = make_result(steer=np.full(1000, 0.01))
    ref_s = np.linspace(0, 100, 50)
    assert m.rmse_steer_deg(r, ref_s, np.zeros(50)) == pytest.approx(math.degrees(0.01))
    assert m.rmse_steer_deg(r, ref_s, np.full(50, 0.01)) == pytest.approx(0.0)


def test_switches_and_comfort():
    active = np.array([0] * 300 + [1] * 300 + [0] * 400)
    r = make_result(active=active)
    assert m.switches(r) == 2
    r.yaw_rate = np.full(1000, 0.1)  # v = 10 m/s -> a_y = 1 m/s^2, no jerk
    assert m.peak_lat_accel(r) == pytest.approx(1.0)
    assert m.rms_lat_jerk(r) == pytest.approx(0.0, abs=1e-9)
    r.steer = np.arange(1000) * 0.001  # 0.1 rad/s
    assert m.steer_rate_rms_deg(r) == pytest.approx(math.degrees(0.1))


def test_shadow_rmse_ignores_cycles_without_a_command():
    tr = ShadowTrace(t=np.arange(4.0), s=np.arange(4.0), steer=np.array([0.1, np.nan, 0.1, 0.1]),
                     reference=np.zeros(4))
    assert m.rmse_steer_shadow_deg(tr) == pytest.approx(math.degrees(0.1))
    none = ShadowTrace(t=np.arange(2.0), s=np.arange(2.0), steer=np.full(2, np.nan), reference=np.zeros(2))
    assert m.rmse_steer_shadow_deg(none) is None


def test_summary_has_every_key_and_nulls_tracking_metrics_of_a_failed_run():
    ok = summarize(make_result(), make_result())
    assert set(METRIC_KEYS) <= set(ok)
    assert all(ok[k] is not None and math.isfinite(ok[k]) for k in TRACKING_KEYS)
    assert ok["failed_at_m"] is None and ok["success"] is True
    assert ok["step_time_us_median"] == pytest.approx(12.0)
    bad = summarize(make_result(success=False), make_result())
    assert bad["success"] is False and bad["failed_at_m"] == 9.0
    assert all(bad[k] is None for k in TRACKING_KEYS)
    assert bad["switches"] == 0 and bad["failure_reason"] == "test"


def test_largest_steering_jump_at_a_switch():
    steer = np.zeros(1000)
    steer[300:] = 0.01  # a 0.01 rad step exactly when control changes hands
    active = np.array([0] * 300 + [1] * 700)
    assert m.max_switch_jump_deg(make_result(steer=steer, active=active)) == pytest.approx(math.degrees(0.01))
    assert m.max_switch_jump_deg(make_result()) is None


def test_the_papers_rows_agree_with_its_success_column_and_spec_section_8():
    """Every row of Tables 4 and 5 as the bench prints it: a failed run has no tracking metric
    (the paper's "-") but its shadow RMSE(steer); the Success column is SPEC's; the scenes the
    paper did not drive have no row."""
    from hybridtrack.metrics.paper import COLUMNS, paper_result

    failing = {("roundabout", "pp-vision"), ("roundabout", "pp-gps"), ("intersection", "pp-vision"),
               ("tunnel", "pp-gps"), ("tunnel", "stanley-gps")}
    scenes = ("straight", "slight_curve", "steep_curve", "junctions", "roundabout", "intersection", "tunnel")
    for scene in scenes:
        for tracker in ("pp-vision", "pp-gps", "stanley-gps", "hybrid-paper", "hybrid"):
            row = paper_result(scene, tracker)
            assert set(row) == set(COLUMNS)
            assert row["success"] is ((scene, tracker) not in failing)
            if not row["success"]:
                assert row["rmse_lateral_m"] is None and row["distance_m"] is None
            if scene != "tunnel" or row["success"]:
                assert row["rmse_steer_deg"] > 0.0
        assert paper_result(scene, "hybrid-paper") == paper_result(scene, "hybrid")  # the paper has one hybrid
    assert paper_result("circuit", "hybrid") is None and paper_result("shuttle", "pp-vision") is None

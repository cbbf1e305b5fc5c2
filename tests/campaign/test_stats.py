import math

import pytest
from scipy.stats import binomtest

from hybridtrack.campaign.failures import classify
from hybridtrack.campaign.stats import summarize_campaign, wilson


@pytest.mark.parametrize(("k", "n"), [(0, 10), (3, 10), (10, 10), (47, 60), (299, 300)])
def test_wilson_interval_matches_scipy_and_stays_in_bounds(k, n):
    lo, hi = wilson(k, n)
    ref = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert lo == pytest.approx(ref.low, abs=1e-9) and hi == pytest.approx(ref.high, abs=1e-9)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


def test_wilson_edge_cases():
    assert wilson(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson(5, 3)


def _run(road, seed, tracker, ok, cause="other"):
    return {"scenario": road, "file": f"/x/{road}.yaml", "seed": seed, "tracker": tracker, "success": ok,
            **({} if ok else {"cause": cause})}


TRACKERS = ["reference", "pp-vision", "pp-gps", "stanley-gps", "hybrid-paper", "hybrid"]


def _drive(road, seed, ok):
    return [_run(road, seed, t, t in ok, "safe stop" if t == "hybrid" else "other") for t in TRACKERS]


def test_summary_rates_bound_and_misses_on_synthetic_runs():
    runs = (_drive("a", 0, {"reference", "pp-vision", "hybrid", "hybrid-paper"})
            + _drive("a", 1, {"reference", "stanley-gps", "hybrid-paper"})  # hybrid misses a bound drive
            + _drive("b", 0, {"reference", "hybrid"})  # no single tracker: not in the bound
            + _drive("c", 0, {"pp-gps", "hybrid", "hybrid-paper"}))  # the reference failed: not drivable
    s = summarize_campaign(runs, TRACKERS)
    assert s["hybrid"]["runs"] == 4 and s["hybrid"]["successes"] == 3
    assert s["hybrid"]["success_rate"] == 0.75
    assert s["hybrid"]["wilson95"] == pytest.approx(list(wilson(3, 4)))
    assert s["drives"] == 4 and s["roads"] == 3 and s["seeds"] == [0, 1]
    best = s["best_single"]
    assert best["drives"] == 3
    assert best["hybrid"]["missed"] == [{"road": "/x/a.yaml", "scenario": "a", "seed": 1}]
    assert best["hybrid-paper"]["missed"] == []
    ref_ok = s["reference_ok"]
    assert ref_ok["drives"] == 3 and ref_ok["hybrid"]["successes"] == 2
    assert s["not_drivable"] == ["c"]
    assert s["causes"]["hybrid"] == {"safe stop": 1}
    assert math.isclose(s["pp-gps"]["success_rate"], 0.25)


def _failed(tracker, reason, in_control, road=None, signals=None, speed=30.0, error=None):
    rec = {"tracker": tracker, "success": False, "failure_reason": reason,
           "failure": {"in_control": in_control, "speed_kmh": speed,
                       "road": {"tags_near": [], "min_radius_m": None, **(road or {})},
                       "signals_2s": {"gps_reliable": 1.0, "lane_reliable": 1.0, **(signals or {})}}}
    if error:
        rec["error"] = error
    return rec


def test_a_reference_that_crashed_is_an_error_not_an_undrivable_road():
    crashed = [{**r, "success": False, "cause": "error", "error": "ZeroDivisionError"} for r in _drive("d", 0, set())]
    s = summarize_campaign(_drive("a", 0, {"reference"}) + _drive("c", 0, set()) + crashed, TRACKERS)
    assert s["not_drivable"] == ["c"]


@pytest.mark.parametrize(("rec", "cause"), [
    (_failed("hybrid", "error: boom", "-", error="ValueError: boom"), "error"),
    (_failed("hybrid", "time limit of 600 s reached", "hybrid"), "time limit"),
    (_failed("hybrid", "stopped by the minimal-risk manoeuvre at s = 3.0 m", "stopped"), "safe stop"),
    (_failed("stanley-gps", "footprint crossed", "stanley-gps", signals={"gps_reliable": 0.4}),
     "GPS tracker on degraded GNSS"),
    (_failed("hybrid", "footprint crossed", "pp-vision", road={"tags_near": ["roundabout"]}),
     "roundabout or intersection"),
    (_failed("pp-vision", "footprint crossed", "pp-vision", signals={"lane_reliable": 0.2}), "vision path unreliable"),
    (_failed("hybrid", "footprint crossed", "pp-gps", road={"min_radius_m": 40.0}), "pure pursuit in a curve"),
    (_failed("stanley-gps", "footprint crossed", "stanley-gps", speed=80.0), "Stanley at speed"),
    (_failed("stanley-gps", "footprint crossed", "stanley-gps"), "other"),
])
def test_failure_causes_follow_the_documented_rules(rec, cause):
    assert classify(rec) == cause

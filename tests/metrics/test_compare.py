import pytest

from hybridtrack.metrics.compare import compare


def rec(scene, tracker, seed, steer, success=True, switches=0, jump=None):
    return {"scenario": scene, "tracker": tracker, "seed": seed, "success": success,
            "rmse_steer_deg": steer if success else None, "switches": switches, "max_switch_jump_deg": jump}


def test_paired_difference_its_standard_error_and_the_no_worse_count():
    records = [rec("a", "hybrid", 0, 0.10), rec("a", "hybrid-paper", 0, 0.12, switches=4, jump=0.5),
               rec("a", "hybrid", 1, 0.11, switches=1, jump=0.2),
               rec("a", "hybrid-paper", 1, 0.10, switches=2, jump=0.3)]
    (row,) = compare(records)
    assert row["seeds"] == [0, 1] and row["paired_runs"] == 2
    assert row["rmse_steer_deg"] == pytest.approx(0.105) and row["baseline_rmse_steer_deg"] == pytest.approx(0.11)
    assert row["rmse_steer_diff_deg"] == pytest.approx(-0.005)  # (-0.02 + 0.01) / 2
    assert row["rmse_steer_diff_se_deg"] == pytest.approx(0.015)  # std(ddof=1) 0.0212 / sqrt(2)
    assert row["steer_no_worse_runs"] == 1
    assert row["max_switch_jump_deg"] == 0.2 and row["baseline_max_switch_jump_deg"] == 0.5
    assert row["jump_smaller"] is True and (row["switches"], row["baseline_switches"]) == (1, 4)


def test_failed_runs_are_left_out_of_the_pairs_and_counted_as_failures():
    records = [rec("a", "hybrid", 0, 0.1), rec("a", "hybrid-paper", 0, 0.2, success=False),
               rec("a", "hybrid", 1, 0.1), rec("a", "hybrid-paper", 1, 0.2)]
    (row,) = compare(records)
    assert (row["success"], row["baseline_success"], row["paired_runs"]) == (2, 1, 1)
    assert row["rmse_steer_diff_deg"] == pytest.approx(-0.1) and row["rmse_steer_diff_se_deg"] is None


@pytest.mark.parametrize(("jump", "base_jump", "smaller"), [(None, None, None), (None, 0.4, True), (0.1, None, False),
                                                            (0.5, 0.4, False)])
def test_a_run_without_a_switch_has_no_jump(jump, base_jump, smaller):
    records = [rec("a", "hybrid", 0, 0.1, jump=jump), rec("a", "hybrid-paper", 0, 0.1, jump=base_jump)]
    assert compare(records)[0]["jump_smaller"] is smaller


def test_scenes_without_both_trackers_are_skipped():
    records = [rec("a", "hybrid", 0, 0.1), rec("b", "hybrid", 0, 0.1), rec("b", "hybrid-paper", 0, 0.1)]
    assert [r["scenario"] for r in compare(records)] == ["b"]

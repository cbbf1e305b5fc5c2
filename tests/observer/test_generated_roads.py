"""Closed loop on generated tuning roads where the paper's observer leaves the lane and ours does not."""

import pytest
import yaml

from hybridtrack.roads import generate_road
from hybridtrack.sim import simulate

ROADS = [  # (profile, road seed < 1000): what goes wrong for hybrid-paper
    ("mixed", 9),  # pp-vision kept in a 38 m curve at 29 km/h: it cuts the entry and runs wide at the exit
    ("mixed", 3),  # an intersection while RTK is still reacquiring: nothing reliable, dead reckoning bridges it
    ("urban", 0),
    ("rural", 15),
]


@pytest.mark.slow
@pytest.mark.parametrize(("profile", "seed"), ROADS)
def test_hybrid_foresees_what_hybrid_paper_runs_into(tmp_path, profile, seed):
    path = tmp_path / f"{profile}-{seed}.yaml"
    path.write_text(yaml.safe_dump(generate_road(seed, profile)))
    ours = simulate(str(path), "hybrid", 0)
    paper = simulate(str(path), "hybrid-paper", 0)
    assert ours.success, ours.failure_reason
    assert not paper.success
    foresight = [s for s in ours.extras["switch_log"] if "foresee" in s["why"] or "dead-reckoning" in s["why"]]
    assert foresight  # it got there by the new rules, not by luck of the table

"""The fault model: schedules drawn deterministically within their ranges, events checked, the
``faults:`` key of a scenario file, and the per-scene random streams."""

import math
import re
from importlib import resources

import numpy as np
import pytest
import yaml

from hybridtrack.errors import ScenarioError
from hybridtrack.faults import INTENSITIES, KINDS, Fault, FaultError, draw_schedule, fault_rng
from hybridtrack.faults.model import SIGNED
from hybridtrack.maps import load_scenario
from hybridtrack.sim.simulator import _seeded


def test_a_schedule_is_the_same_for_the_same_seed_and_differs_between_seeds_and_scenes():
    a = draw_schedule(5, "shuttle", 240.0, "mid")
    assert a == draw_schedule(5, "shuttle", 240.0, "mid")
    assert a.faults != draw_schedule(6, "shuttle", 240.0, "mid").faults
    assert a.faults != draw_schedule(5, "straight", 240.0, "mid").faults


@pytest.mark.parametrize("intensity", list(INTENSITIES))
def test_drawn_events_lie_in_the_intensitys_share_of_each_range(intensity):
    rate, share = INTENSITIES[intensity]
    counts = []
    for seed in range(60):
        sched = draw_schedule(seed, "x", 120.0, intensity)
        counts.append(len(sched))
        for f in sched.faults:
            k = KINDS[f.kind]
            assert 5.0 <= f.start <= 120.0
            (d0, d1), (m0, m1) = k.duration, k.magnitude
            assert d0 - 0.01 <= f.duration <= d0 + share * (d1 - d0) + 0.01
            assert m0 - 1e-3 <= abs(f.magnitude) <= m0 + share * (m1 - m0) + 1e-3  # IMU faults go either way
    assert min(counts) >= 1
    assert abs(np.mean(counts) - rate * 2.0) < 0.5 * rate + 0.5  # Poisson with the rate per minute over 2 min


def test_imu_faults_are_drawn_either_way_and_the_intensities_pair_their_events():
    signs = {math.copysign(1.0, f.magnitude) for seed in range(40)
             for f in draw_schedule(seed, "x", 300.0, "mid", list(SIGNED)).faults}
    assert signs == {-1.0, 1.0}
    for seed in range(10):  # the first events drawn are the same kinds at the same times, larger at high
        mid, high = ({(f.kind, f.start): f for f in draw_schedule(seed, "shuttle", 240.0, i).faults}
                     for i in ("mid", "high"))
        assert len(mid.keys() & high.keys()) == min(len(mid), len(high))
        assert all(abs(high[k].magnitude) >= abs(mid[k].magnitude) for k in mid.keys() & high.keys())


def test_a_kind_filter_draws_only_those_kinds():
    for seed in range(20):
        assert set(draw_schedule(seed, "x", 100.0, "high", ["multipath", "wheel_dropout"]).kinds()) <= {
            "multipath", "wheel_dropout"}


@pytest.mark.parametrize("bad, match", [
    (dict(kind="sunspots", start=1.0, duration=1.0), "unknown fault kind 'sunspots'"),
    (dict(kind="multipath", start=-1.0, duration=1.0, magnitude=3.0), "start must be >= 0"),
    (dict(kind="multipath", start=1.0, duration=0.0, magnitude=3.0), "duration must be in"),
    # so late that start + 0.05 s == start: an RTK flap's plan of toggles never ended (10^5 fuzz cases, 24 GB)
    (dict(kind="rtk_flap", start=1e300, duration=10.0, magnitude=1.0), "at most 1e"),
    (dict(kind="multipath", start=1.0, duration=1.0, magnitude=float("nan")), "finite number"),
    (dict(kind="actuator_rate", start=1.0, duration=1.0, magnitude=1.5), "magnitude must be in"),
])
def test_an_impossible_event_is_a_typed_error_naming_it(bad, match):
    with pytest.raises(FaultError, match=match):
        Fault(**bad)


@pytest.mark.parametrize("bad", [(-1, "mid"), (1, "extreme")])
def test_a_bad_seed_or_intensity_is_refused(bad):
    with pytest.raises(FaultError):
        draw_schedule(bad[0], "x", 60.0, bad[1])


def _with_faults(tmp_path, faults):
    data = yaml.safe_load(resources.files("hybridtrack.maps").joinpath("scenarios/straight.yaml").read_text())
    data["faults"] = faults
    path = tmp_path / "straight_faults.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_scenario_file_can_name_its_faults(tmp_path):
    sc = load_scenario(_with_faults(tmp_path, [{"kind": "multipath", "at": 6.0, "for": 1.5, "magnitude": 4.0},
                                               {"kind": "camera_dropout", "at": 3.0, "for": 0.5}]))
    assert [f.kind for f in sc.faults] == ["camera_dropout", "multipath"]  # sorted by start
    assert sc.faults[1] == Fault("multipath", 6.0, 1.5, 4.0)


@pytest.mark.parametrize("faults, key", [
    ([{"kind": "multipath", "at": 1.0}], "faults[0].for"),
    ([{"kind": "lightning", "at": 1.0, "for": 1.0}], "faults[0]"),
    ([{"kind": "multipath", "at": 1.0, "for": 1.0, "when": 3}], "faults[0].when"),
    ({"kind": "multipath"}, "faults"),
])
def test_a_broken_faults_key_names_the_file_and_key(tmp_path, faults, key):
    with pytest.raises(ScenarioError, match=re.escape(f"key '{key}'")):
        load_scenario(_with_faults(tmp_path, faults))


def test_no_random_stream_is_shared_between_scenes_events_or_seeds():
    draws = {(scene, seed): [float(g.random()) for g in _seeded(seed, scene, 4)]
             for scene in ("straight", "tunnel") for seed in (0, 1)}
    flat = [v for vs in draws.values() for v in vs]
    assert len(set(flat)) == len(flat)
    ev = [float(fault_rng(0, "straight", i).random()) for i in range(3)] + [float(fault_rng(0, "tunnel", 0).random())]
    assert len(set(ev)) == len(ev)

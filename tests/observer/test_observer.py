import pytest

from hybridtrack.observer.hybrid import select
from hybridtrack.observer.reliability import gps_reliable
from hybridtrack.sensors.nmea import NmeaReader, fix_from_gga, format_gga, parse_sentence
from hybridtrack.sim import simulate


def _fix(line, stamp=None):
    from dataclasses import replace

    fix = fix_from_gga(parse_sentence(line))
    return replace(fix, stamp=stamp)


@pytest.mark.parametrize(("quality", "hdop", "expected"), [(4, 0.8, True), (4, 2.9, True), (4, 3.0, False),
                                                            (5, 0.8, False), (1, 0.8, False), (2, 0.8, False),
                                                            (0, 99.9, False)])
def test_gps_reliability_is_paper_table_2(quality, hdop, expected):
    lat, lon = (None, None) if quality == 0 else (35.7, 128.45)
    assert gps_reliable(_fix(format_gga(10.0, lat, lon, quality, hdop, 12))) is expected


def test_gps_reliability_on_real_receivers(shared_data):
    for log, expected in (("nmea-rtk.log", {2: False, 4: True}), ("skytraq-PX1172RH_DS.log", {5: False})):
        with open(shared_data / "nmea" / log) as f:
            fixes = NmeaReader().read_lines(f)
        for fix in fixes:
            assert gps_reliable(fix) is expected[fix.quality]


def test_bad_and_stale_fixes_are_unreliable():
    good = format_gga(10.0, 35.7, 128.45, 4, 0.8, 12)
    reader = NmeaReader()
    assert reader.feed(good[:-2] + "00") is None and reader.rejected == 1  # checksum
    assert reader.feed(good[:30]) is None and reader.rejected == 2  # truncated
    assert gps_reliable(None) is False
    assert gps_reliable(_fix(good, stamp=1.0), now=5.0) is False  # 4 s old
    assert gps_reliable(_fix(good, stamp=4.9), now=5.0) is True


@pytest.mark.parametrize(("gps", "complex_road", "lanes", "tracker"), [
    (False, False, False, "pp-vision"), (False, True, True, "pp-vision"),
    (True, True, True, "stanley-gps"), (True, True, False, "stanley-gps"),
    (True, False, True, "pp-vision"), (True, False, False, "pp-gps"),
])
def test_selection_is_paper_table_3(gps, complex_road, lanes, tracker):
    assert select(gps, complex_road, lanes) == tracker


@pytest.mark.parametrize("name", ["hybrid-paper", "hybrid"])
def test_hybrid_trackers_hand_over_on_the_roundabout_and_in_the_tunnel(name):
    rb = simulate("roundabout", name, seed=0)
    assert rb.success, rb.failure_reason
    assert "stanley-gps" in rb.active_names  # the complex road is Stanley's
    tn = simulate("tunnel", name, seed=0)
    assert tn.success, tn.failure_reason
    inside = (tn.s > tn.scenario.gnss_zones[0].start + 5) & (tn.s < tn.scenario.gnss_zones[0].end)
    assert {tn.active_names[i] for i in set(tn.active[inside]) if i >= 0} == {"pp-vision"}


def test_hybrid_debounces_one_unreliable_frame_but_not_a_missing_path_nor_a_start_without_a_good_one():
    from types import SimpleNamespace

    import numpy as np

    from hybridtrack.maps.scenario import load_scenario
    from hybridtrack.observer.hybrid import IMPROVED, PAPER, Hybrid
    from hybridtrack.observer.reliability import lane_reliable
    from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

    def obs(t, path=True, reliable=1):
        return SimpleNamespace(t=t, lanes=SimpleNamespace(path=np.zeros((31, 2)) if path else None,
                                                          lane_reliability=reliable))

    def lanes_ok(hybrid, o):
        return hybrid._lanes_ok(o, lane_reliable(o.lanes))

    sc = load_scenario("straight")
    h = Hybrid(CAR, sc.hdmap, IMPROVED, "hybrid")
    assert not lanes_ok(h, obs(0.0, reliable=0))  # no reliable path seen yet: nothing to steer on, Table 3
    h._good_lanes = obs(0.0).lanes  # what the vision gate keeps (_run_all)
    assert lanes_ok(h, obs(0.0))
    assert lanes_ok(h, obs(0.05, reliable=0))  # an outlier frame: still reliable
    assert lanes_ok(h, obs(0.10))
    assert lanes_ok(h, obs(0.15, reliable=0))
    assert not lanes_ok(h, obs(0.25, reliable=0))  # unreliable for 0.1 s: now it counts
    assert not lanes_ok(h, obs(0.30, path=False))  # no path: at once
    paper = Hybrid(CAR, sc.hdmap, PAPER, "hybrid-paper")
    assert not lanes_ok(paper, obs(0.0, reliable=0))  # Table 3 exactly: no debounce


def test_hybrid_blends_in_the_tracker_the_map_announces_before_the_switch():
    import numpy as np

    from hybridtrack.maps.scenario import load_scenario
    from hybridtrack.observer.hybrid import IMPROVED, Hybrid
    from hybridtrack.trackers.base import SteeringCommand
    from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

    sc = load_scenario("roundabout")
    start = float(np.argmax(sc.hdmap._complex)) * 0.1  # where the complex flag comes on
    assert sc.hdmap.distance_to_complex_change(start - 2.0, 4.0) == pytest.approx(2.0, abs=1e-9)
    assert sc.hdmap.distance_to_complex_change(start - 5.0, 4.0) is None
    h = Hybrid(CAR, sc.hdmap, IMPROVED, "hybrid")  # anticipates 0.5 s: 4 m at 8 m/s
    h._last = {name: SteeringCommand(steer, source=name)
               for name, steer in (("pp-vision", 0.1), ("pp-gps", 0.0), ("stanley-gps", 0.3))}
    h.trackers["pp-gps"].client.s = start - 2.0
    assert h._anticipated(0.1, "pp-vision", True, False, True, 8.0) == pytest.approx(0.2)  # halfway
    assert h._anticipated(0.1, "pp-vision", False, False, True, 8.0) == 0.1  # no GPS: no map switch coming
    h.trackers["pp-gps"].client.s = start - 5.0
    assert h._anticipated(0.1, "pp-vision", True, False, True, 8.0) == 0.1  # still beyond the horizon


def test_hybrid_steers_pp_vision_on_the_last_reliable_path_while_gps_can_take_over():
    from types import SimpleNamespace

    import numpy as np

    from hybridtrack.maps.scenario import load_scenario
    from hybridtrack.observer.hybrid import IMPROVED, PAPER, Hybrid
    from hybridtrack.trackers.base import Observation, SteeringCommand
    from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

    seen = []

    class Probe:
        rate_hz = 20.0

        def command(self, obs):
            seen.append(obs.lanes)
            return SteeringCommand(0.0, source="pp-vision")

    good = SimpleNamespace(path=np.zeros((31, 2)), lane_reliability=1)
    bad = SimpleNamespace(path=np.ones((31, 2)), lane_reliability=0)
    sc = load_scenario("straight")
    for params, expected in ((IMPROVED, [good, good, bad]), (PAPER, [good, bad, bad])):
        h = Hybrid(CAR, sc.hdmap, params, "h")
        h.trackers = {"pp-vision": Probe()}
        h._next_run = {"pp-vision": -1e9}
        seen.clear()
        h._run_all(Observation(t=0.0, speed=5.0, lanes=good), True, True)
        h._run_all(Observation(t=0.05, speed=5.0, lanes=bad), True, False)  # an outlier: the last good path
        h._run_all(Observation(t=0.10, speed=5.0, lanes=bad), False, False)  # no GPS to fall back on: as it is
        assert seen == expected

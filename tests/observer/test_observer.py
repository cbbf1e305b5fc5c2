import math

import pytest

from hybridtrack.errors import ObservationError
from hybridtrack.observer.hybrid import select
from hybridtrack.observer.reliability import gps_reliable
from hybridtrack.sensors.nmea import NmeaReader, fix_from_gga, format_gga, parse_sentence
from hybridtrack.sim import simulate
from hybridtrack.sim.simulator import Simulator
from hybridtrack.trackers import Observation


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


def _drive(hybrid, frames, gps=True, v=8.0, s0=20.0):
    """Feed ``hybrid`` one observation every 0.05 s, as a car sees it centred in its lane on the
    straight built-in road: exact IMU, a GNSS fix (RTK fixed, or a plain fix without ``gps``), and
    per frame a vision path along the lane ("good"), the same path failing equation 7 ("outlier"),
    one 1 m to the left failing it ("left"), or none ("none"). Returns the commands."""
    import math

    import numpy as np

    from hybridtrack.lanes import LaneResult
    from hybridtrack.sensors import GnssFix, ImuSample
    from hybridtrack.trackers import Observation
    from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

    out = []
    for k, kind in enumerate(frames):
        t = k * 0.05
        x, y, yaw = hybrid.hdmap.pose_at(s0 + v * t)
        antenna = (x + CAR.gnss_x * math.cos(yaw), y + CAR.gnss_x * math.sin(yaw))
        fix = GnssFix(time_of_day=t, lat=35.7, lon=128.45, quality=4 if gps else 1, hdop=0.8 if gps else 5.0,
                      satellites=12, stamp=t, utm=antenna)
        path = None if kind == "none" else np.column_stack([np.linspace(5.0, 30.0, 31),
                                                            np.full(31, 1.0 if kind == "left" else 0.0)])
        lanes = LaneResult(path=path, lane_reliability=int(kind == "good"), lanes=(), lane_width=3.5, stamp=t,
                           offset_at_vehicle=None if path is None else float(path[0, 1]),
                           source="none" if path is None else "both")
        out.append(hybrid.command(Observation(t=t, speed=v, gnss=fix, imu=ImuSample(t, yaw, 0.0), lanes=lanes)))
    return out


def test_hybrid_debounces_one_unreliable_frame_but_not_a_missing_path_nor_a_start_without_a_good_one():
    from hybridtrack.maps.scenario import load_scenario
    from hybridtrack.observer.hybrid import IMPROVED, PAPER, Hybrid
    from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

    hd = load_scenario("straight").hdmap
    frames = ["good"] * 10 + ["outlier"] + ["good"] * 10 + ["outlier"] * 4 + ["good"] * 20 + ["none"]
    who = [c.source for c in _drive(Hybrid(CAR, hd, IMPROVED), frames)]
    assert who[:21] == ["pp-vision"] * 21  # one outlier frame: control stays with the vision path
    # unreliable for 0.15 s: now it counts (Table 3: GPS and no lanes; in hybrid stanley-plus fills that row)
    assert who[24] == "stanley-gps"
    assert who[44] == "pp-vision" and who[45] == "stanley-gps"  # no path at all: at once (past the dwell time)
    paper = [c.source for c in _drive(Hybrid(CAR, hd, PAPER), frames)]
    assert paper[10] == "pp-gps"  # Table 3 exactly: no debounce
    start = [c.source for c in _drive(Hybrid(CAR, hd, IMPROVED), ["outlier", "outlier"])]
    assert start == ["stanley-gps", "stanley-gps"]  # no reliable path seen yet: nothing to debounce towards


def test_hybrid_blends_in_the_tracker_the_map_announces_before_the_switch():
    import numpy as np

    from hybridtrack.maps.scenario import load_scenario
    from hybridtrack.observer.hybrid import IMPROVED, anticipate
    from hybridtrack.trackers.base import SteeringCommand

    hd = load_scenario("roundabout").hdmap
    stations = np.arange(0.0, hd.length, 0.1)
    start = float(stations[np.argmax([hd.is_complex(s) for s in stations])])  # where the complex flag comes on
    assert hd.distance_to_complex_change(start - 2.0, 4.0) == pytest.approx(2.0, abs=1e-6)
    assert hd.distance_to_complex_change(start - 5.0, 4.0) is None
    stanley = SteeringCommand(0.3, source="stanley-gps")  # what the map will call for

    def blended(station, gps_ok=True, coming=stanley):  # hybrid anticipates 0.5 s: 4 m at 8 m/s
        return anticipate(0.1, coming, "pp-vision", hd, station, 8.0, IMPROVED.anticipate, gps_ok)

    assert blended(start - 2.0) == pytest.approx(0.2, abs=1e-6)  # halfway
    assert blended(start - 2.0, gps_ok=False) == 0.1  # no GPS: no map switch coming
    assert blended(start - 5.0) == 0.1  # still beyond the horizon
    assert blended(start - 2.0, coming=SteeringCommand(None, source="stanley-gps")) == 0.1  # nothing to blend in
    assert blended(None) == 0.1  # not matched on the map yet


def test_hybrid_steers_pp_vision_on_the_last_reliable_path_while_gps_can_take_over():
    """An outlier frame (a path 1 m to the left that fails equation 7) inside the debounce: with GPS
    to fall back on, pp-vision keeps steering on the last reliable path; without GPS it has only
    that frame and steers towards it."""
    from hybridtrack.maps.scenario import load_scenario
    from hybridtrack.observer.hybrid import IMPROVED, Hybrid
    from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

    hd = load_scenario("straight").hdmap
    frames = ["good"] * 10 + ["left"]
    with_gps = _drive(Hybrid(CAR, hd, IMPROVED), frames)
    assert with_gps[-1].source == "pp-vision" and with_gps[-1].steer == pytest.approx(with_gps[-2].steer, abs=1e-3)
    without = _drive(Hybrid(CAR, hd, IMPROVED), frames, gps=False)
    assert without[-1].source == "pp-vision" and without[-1].steer > without[-2].steer + 0.005


@pytest.mark.parametrize("bad", [math.inf, 1e300, -1e300, math.nan])
def test_a_speed_that_is_no_speed_is_a_typed_error_even_while_dead_reckoning(bad):
    # 12 s into the tunnel the hybrid steers on its dead-reckoned pose; a wheel speed of inf or
    # 1e300 used to reach math.cos and round() there and raise ValueError or OverflowError
    sim = Simulator("tunnel", "hybrid", 0)
    while sim.step() and sim.tick * sim.cfg.dt < 12.0:
        pass
    assert sim.driver.dr.source == "dead reckoning"
    t = sim.tick * sim.cfg.dt
    for k in range(1, 4):
        obs = Observation(t=t + 0.05 * k, speed=bad, gnss=sim.latest_fix, imu=sim.latest_imu,
                          lanes=sim.latest_lanes, last_steer=sim.steer_cmd)
        with pytest.raises(ObservationError, match="speed must be finite"):
            sim.driver.command(obs)
    while sim.step():  # the refused cycles left nothing behind: the drive goes on as if they never came
        pass
    assert sim.success and sim.result().x[-1] == simulate("tunnel", "hybrid", 0).x[-1]

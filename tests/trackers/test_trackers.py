import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridtrack.errors import HybridtrackError, ObservationError, PathError
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.sensors.imu import ImuSample
from hybridtrack.sensors.nmea import GnssFix
from hybridtrack.trackers import (
    PP_VISION,
    STANLEY,
    Observation,
    PurePursuit,
    PurePursuitGps,
    Stanley,
    StanleyGps,
    make_tracker,
    tracker_names,
)
from hybridtrack.trackers.stanley import stanley_angle
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

SC = load_scenario("slight_curve")


def test_the_three_trackers_are_registered():
    assert tracker_names()[:4] == ["reference", "pp-vision", "pp-gps", "stanley-gps"]
    for name in ("pp-vision", "pp-gps", "stanley-gps"):
        t = make_tracker(name, CAR, SC.hdmap)
        assert t.name == name and t.rate_hz > 0 and t.needs


def test_pure_pursuit_on_a_straight_path_ahead_steers_straight_and_towards_an_offset():
    pp = PurePursuit(CAR, PP_VISION)
    straight = np.column_stack([np.linspace(0, 30, 31), np.zeros(31)])
    assert pp.steer(straight, (0.0, 0.0, 0.0), 10.0).steer == pytest.approx(0.0)
    pp.reset()
    left = straight + [0.0, 0.5]
    steers = [pp.steer(left, (0.0, 0.0, 0.0), 10.0).steer for _ in range(40)]
    # towards the offset without turning back (the filter's integral overshoots by < 1e-10 rad)
    assert steers[-1] > 0 and all(b >= a - 1e-9 for a, b in zip(steers, steers[1:], strict=False))
    assert max(np.diff(steers)) <= PP_VISION.threshold + 1e-12  # Algorithm 2


def test_stanley_law_and_signs():
    p = STANLEY
    assert stanley_angle(0.1, 0.0, 10.0, p) == pytest.approx(p.k1 * 0.1)
    assert stanley_angle(0.0, 0.5, 10.0, p) == pytest.approx(p.k2 * math.atan(p.k * 0.5 / (p.ks + 10.0)))
    tr = Stanley(CAR, STANLEY)
    path = np.column_stack([np.arange(30.0), np.zeros(30)])  # along +x
    # rear axle 1 m right of the path, heading along it: steer left (positive)
    assert tr.steer(path, (2.0, -1.0, 0.0), 5.0).steer > 0
    assert tr.steer(path, (2.0, 1.0, 0.0), 5.0).steer < 0
    # nose turned 0.2 rad left: the front axle is L sin(0.2) left of the path (e < 0)
    e = -CAR.wheelbase * math.sin(0.2)
    expected = -p.k1 * 0.2 + p.k2 * math.atan(p.k * e / (p.ks + 5.0))
    assert tr.steer(path, (2.0, 0.0, 0.2), 5.0).steer == pytest.approx(expected, abs=2e-3)


def _obs(t=1.0, speed=10.0, yaw=0.0, fix_age=0.05, imu_age=0.0, lat=35.701, lon=128.453, quality=4):
    fix = GnssFix(time_of_day=0.0, lat=lat, lon=lon, quality=quality, hdop=0.8, satellites=12, stamp=t - fix_age)
    return Observation(t=t, speed=speed, gnss=fix, imu=ImuSample(stamp=t - imu_age, yaw=yaw, yaw_rate=0.0))


@pytest.mark.parametrize(("kw", "match"), [
    ({"speed": float("nan")}, "speed is not finite"),
    ({"yaw": float("nan")}, "yaw is not finite"),
    ({"fix_age": 2.0}, "GNSS data is stale"),
    ({"imu_age": 1.0}, "IMU data is stale"),
    ({"quality": 0, "lat": None, "lon": None}, "no position"),
])
def test_gps_trackers_refuse_bad_observations(kw, match):
    for name in ("pp-gps", "stanley-gps"):
        with pytest.raises(ObservationError, match=match):
            make_tracker(name, CAR, SC.hdmap).command(_obs(**kw))


def test_gnss_pose_is_the_lever_arm_removed_and_the_fix_carried_forward():
    from hybridtrack.geo import fix_to_utm
    from hybridtrack.sensors.gnss import antenna_to_rear_axle
    from hybridtrack.trackers.localization import LocalizationParams, gnss_pose

    for age, yaw in ((0.0, 0.3), (0.08, -2.0)):
        obs = _obs(speed=10.0, yaw=yaw, fix_age=age)
        x, y = antenna_to_rear_axle(*fix_to_utm(obs.gnss, SC.utm_zone), yaw, CAR.gnss_x)
        pose = gnss_pose(obs, CAR.gnss_x, SC.utm_zone, LocalizationParams())
        assert (pose.x, pose.y) == pytest.approx((x + 10.0 * age * math.cos(yaw), y + 10.0 * age * math.sin(yaw)),
                                                  abs=1e-9)
        assert (pose.yaw, pose.v) == (yaw, 10.0)


def test_vision_tracker_needs_a_fresh_path():
    from hybridtrack.lanes.pipeline import LaneResult

    t = make_tracker("pp-vision", CAR, SC.hdmap)
    with pytest.raises(ObservationError, match="no lane measurement"):
        t.command(Observation(t=1.0, speed=10.0))
    stale = LaneResult(path=np.column_stack([np.linspace(0, 30, 31), np.zeros(31)]), lane_reliability=1,
                       offset_at_vehicle=0.0, lanes=(), lane_width=3.5, source="both", stamp=0.0)
    with pytest.raises(ObservationError, match="stale"):
        t.command(Observation(t=1.0, speed=10.0, lanes=stale))
    none = LaneResult(path=None, lane_reliability=0, offset_at_vehicle=None, lanes=(), lane_width=3.5,
                      source="none", stamp=0.95)
    cmd = t.command(Observation(t=1.0, speed=10.0, lanes=none))
    assert not cmd.ok and "no vision path" in cmd.reason


finite = st.floats(-50, 50, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(pts=st.lists(st.tuples(finite, finite), min_size=2, max_size=40), v=st.floats(0, 40),
       x=finite, y=finite, yaw=st.floats(-4, 4))
def test_property_never_nan_never_beyond_the_limit(pts, v, x, y, yaw):
    path = np.array(pts)
    limit = CAR.max_steer
    for trk in (PurePursuit(CAR, PP_VISION), Stanley(CAR, STANLEY)):
        try:
            delta = trk.steer(path, (x, y, yaw), v).steer
        except (PathError, ObservationError):
            continue  # a clear, typed refusal is allowed; anything else is not
        assert math.isfinite(delta) and abs(delta) <= limit + 1e-12


# --- the library call (SPEC section 11) ---

STRAIGHT = np.column_stack([np.arange(-20.0, 40.0), np.zeros(60)])  # along +x, starting 20 m behind the car


@pytest.mark.parametrize("trk", [PurePursuit(), Stanley()], ids=["pure-pursuit", "stanley"])
def test_a_path_that_starts_behind_the_car_is_windowed_not_refused(trk):
    cmd = trk.steer(STRAIGHT, (0.0, -0.5, 0.0), 8.0)  # 0.5 m right of the path
    assert cmd.ok and cmd.steer > 0.0  # back towards it
    trk.reset()
    world = STRAIGHT @ np.array([[0.0, 1.0], [-1.0, 0.0]]) + [100.0, 50.0]  # the same, turned to +y and moved
    again = trk.steer(world, (100.5, 50.0, math.pi / 2), 8.0)
    assert again.steer == pytest.approx(cmd.steer, abs=1e-9)  # the frame does not matter


@pytest.mark.parametrize(("path", "pose", "speed", "dt", "error", "match"), [
    (np.zeros((5, 3)), (0, 0, 0), 5.0, None, PathError, "shape"),
    (STRAIGHT[:1], (0, 0, 0), 5.0, None, PathError, "at least two"),
    (np.where(np.arange(60)[:, None] == 3, np.nan, STRAIGHT), (0, 0, 0), 5.0, None, PathError, "NaN"),
    (np.repeat(STRAIGHT[:1], 4, axis=0), (0, 0, 0), 5.0, None, PathError, "repeated"),
    (STRAIGHT, (0.0, float("nan"), 0.0), 5.0, None, ObservationError, "pose is not finite"),
    (STRAIGHT, (0.0, 0.0), 5.0, None, ObservationError, "pose must be"),
    (STRAIGHT, (0, 0, 0), float("inf"), None, ObservationError, "speed must be finite"),
    (STRAIGHT, (0, 0, 0), 5.0, 0.0, ObservationError, "dt must be"),
    (STRAIGHT, (0, 0, 0), 1e200, None, ObservationError, "within"),
    (STRAIGHT, (0, 0, 0), None, None, ObservationError, "must be numbers"),
    (STRAIGHT, (0, 0, 0), 5.0, "soon", ObservationError, "must be numbers"),
    ([["a", "b"], [1, 2]], (0, 0, 0), 5.0, None, PathError, "array of numbers"),
    (STRAIGHT, (60.0, 0.0, 0.0), 5.0, None, PathError, "ends behind the rear axle"),
])
def test_bad_calls_get_a_typed_error_naming_the_problem(path, pose, speed, dt, error, match):
    for trk in (PurePursuit(), Stanley()):
        with pytest.raises(error, match=match):
            trk.steer(path, pose, speed, dt)


def test_dt_keeps_the_filter_dynamics_at_another_call_rate():
    """Pure pursuit's filter and rate limit integrate dt: called at 40 Hz with dt = 1/40 it settles
    as at its 20 Hz; called at 40 Hz without dt, the filter would run twice as fast."""
    path = STRAIGHT + [0.0, 1.0]

    def after(seconds, rate, dt):
        pp = PurePursuit(CAR, PP_VISION)
        return [pp.steer(path, (0.0, 0.0, 0.0), 8.0, dt).steer for _ in range(int(seconds * rate))][-1]

    nominal = after(0.15, 20, None)  # about one time constant of the filter (kp = 8 /s)
    assert after(0.15, 20, 1 / 20) == nominal  # the default dt is 1 / rate
    assert after(0.15, 40, 1 / 40) == pytest.approx(nominal, rel=0.1)  # (the discretisation differs)
    assert abs(after(0.15, 40, None) - nominal) > 0.15 * abs(nominal)


def test_a_gps_tracker_without_a_map_is_a_typed_error():
    for cls in (StanleyGps, PurePursuitGps):
        with pytest.raises(HybridtrackError, match="needs an HDMap"):
            cls(CAR, None)
        with pytest.raises(HybridtrackError, match="got Scenario"):
            cls(CAR, SC)


def test_a_path_of_two_points_is_read_without_running_past_its_end():
    """The nearest point may be the last one: the scan still has a segment (no read beyond it)."""
    for path in ([[60.0, 0.0], [40.0, 0.0]], [[0.0, 0.0], [40.0, 0.0]]):
        cmd = PurePursuit().steer(path, (0.0, 0.0, 0.0), 5.0)
        assert cmd.steer == pytest.approx(0.0, abs=1e-12)


def test_a_long_dt_is_integrated_in_steps_and_stays_bounded():
    pp = PurePursuit(CAR, PP_VISION)  # kp = 8 /s: one step of 0.5 s would be unstable
    steers = [pp.steer(STRAIGHT + [0.0, 1.0], (0.0, 0.0, 0.0), 5.0, 0.5).steer for _ in range(2000)]
    assert np.isfinite(steers).all() and max(abs(v) for v in steers) <= CAR.max_steer
    assert abs(steers[-1] - steers[-2]) < 1e-9  # settled, not oscillating
    # a dt of 10^6 s (a fuzzed one) ends settled on the same angle, as fast as one of SETTLED = 30 s
    huge = PurePursuit(CAR, PP_VISION).steer(STRAIGHT + [0.0, 1.0], (0.0, 0.0, 0.0), 5.0, 1e6).steer
    assert huge == pytest.approx(steers[-1], abs=1e-4)


def test_stanley_reads_a_long_path_near_the_car_only():
    s = np.arange(0.0, 4000.0)
    path = np.column_stack([s, np.zeros_like(s)])
    cmd = Stanley().steer(path, (2000.0, -0.5, 0.0), 10.0)  # (a solve of 4000 points would take seconds)
    assert cmd.steer == pytest.approx(Stanley().steer(path[1990:2050], (2000.0, -0.5, 0.0), 10.0).steer)


def test_a_map_match_followed_from_a_stale_station_is_made_afresh():
    from hybridtrack.trackers.localization import follow

    hd = load_scenario("shuttle").hdmap  # the loop passes the tunnel 40 m from the circuit
    i = hd.index(2826.0)
    x, y = float(hd.route.x[i]), float(hd.route.y[i])
    assert abs(hd.project(x, y, 1770.0, 4.0).lateral) > 10.0  # followed from a kilometre back: the tunnel
    assert follow(hd, x, y, 1770.0, 4.0).s == pytest.approx(2826.0, abs=0.5)
    assert follow(hd, x, y, 2825.0, 4.0).s == pytest.approx(2826.0, abs=0.5)


def test_dead_reckoning_reads_rtk_fixed_as_the_nmea_reader_writes_it():
    from hybridtrack.sensors.nmea import QUALITY_RTK_FIXED
    from hybridtrack.trackers.localization import RTK_FIXED

    assert RTK_FIXED == QUALITY_RTK_FIXED

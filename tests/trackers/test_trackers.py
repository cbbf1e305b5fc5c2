import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridtrack.errors import ObservationError, PathError
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.sensors.imu import ImuSample
from hybridtrack.sensors.nmea import GnssFix
from hybridtrack.trackers import Observation, make_tracker, tracker_names
from hybridtrack.trackers.pure_pursuit import PP_VISION, PurePursuit
from hybridtrack.trackers.stanley import STANLEY, StanleyGps, stanley_angle
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

SC = load_scenario("slight_curve")


def test_the_three_trackers_are_registered():
    assert tracker_names()[:4] == ["reference", "pp-vision", "pp-gps", "stanley-gps"]
    for name in ("pp-vision", "pp-gps", "stanley-gps"):
        t = make_tracker(name, CAR, SC)
        assert t.name == name and t.rate_hz > 0 and t.needs


def test_pure_pursuit_on_a_straight_path_ahead_steers_straight_and_towards_an_offset():
    pp = PurePursuit(CAR, PP_VISION)
    straight = np.column_stack([np.linspace(0, 30, 31), np.zeros(31)])
    assert pp.steer_for(straight, 10.0) == pytest.approx(0.0)
    pp.reset()
    left = straight + [0.0, 0.5]
    steers = [pp.steer_for(left, 10.0) for _ in range(40)]
    # towards the offset without turning back (the filter's integral overshoots by < 1e-10 rad)
    assert steers[-1] > 0 and all(b >= a - 1e-9 for a, b in zip(steers, steers[1:], strict=False))
    assert max(np.diff(steers)) <= PP_VISION.threshold + 1e-12  # Algorithm 2


def test_stanley_law_and_signs():
    p = STANLEY
    assert stanley_angle(0.1, 0.0, 10.0, p) == pytest.approx(p.k1 * 0.1)
    assert stanley_angle(0.0, 0.5, 10.0, p) == pytest.approx(p.k2 * math.atan(p.k * 0.5 / (p.ks + 10.0)))
    tr = StanleyGps(CAR, SC)
    path = np.column_stack([np.arange(30.0), np.zeros(30)])  # along +x
    # rear axle 1 m right of the path, heading along it: steer left (positive)
    assert tr.steer_for(path, 2.0, -1.0, 0.0, 5.0) > 0
    tr.reset()
    assert tr.steer_for(path, 2.0, 1.0, 0.0, 5.0) < 0
    tr.reset()
    # nose turned 0.2 rad left: the front axle is L sin(0.2) left of the path (e < 0)
    e = -CAR.wheelbase * math.sin(0.2)
    expected = -p.k1 * 0.2 + p.k2 * math.atan(p.k * e / (p.ks + 5.0))
    assert tr.steer_for(path, 2.0, 0.0, 0.2, 5.0) == pytest.approx(expected, abs=2e-3)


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
            make_tracker(name, CAR, SC).command(_obs(**kw))


def test_gnss_pose_is_the_lever_arm_removed_and_the_fix_carried_forward():
    from hybridtrack.sensors.gnss import antenna_to_rear_axle, fix_to_utm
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

    t = make_tracker("pp-vision", CAR, SC)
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
    pp = PurePursuit(CAR, PP_VISION)
    stan = StanleyGps(CAR, SC)
    for fn in (lambda: pp.steer_for(path, v), lambda: stan.steer_for(path, x, y, yaw, v)):
        try:
            delta = fn()
        except (PathError, ObservationError):
            continue  # a clear, typed refusal is allowed; anything else is not
        assert math.isfinite(delta) and abs(delta) <= limit + 1e-12

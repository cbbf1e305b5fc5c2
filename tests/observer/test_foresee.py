"""The observer's foresight (preview.py), dead reckoning, and the hybrid's choice on constructed inputs."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from hybridtrack.errors import ObservationError, PathError
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.observer.hybrid import IMPROVED, Hybrid, agrees_with_map, choose
from hybridtrack.observer.preview import Preview, distances_to_bad
from hybridtrack.sensors.imu import ImuSample
from hybridtrack.sensors.nmea import GnssFix
from hybridtrack.trackers.base import Observation
from hybridtrack.trackers.localization import DeadReckoning, DeadReckoningParams, LocalizationParams, gnss_pose
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020 as V


def _road(tmp_path, name, road, kmh, width=3.5, same=1, opposing=1):
    data = {"name": name, "origin": {"lat": 35.70, "lon": 128.45, "heading_deg": 0.0},
            "lanes": {"width": width, "same_direction": same, "opposing": opposing, "ego": 1},
            "road": road, "speed": [{"from": 0, "kmh": kmh}]}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_scenario(path)


def _curve(radius):
    return [{"type": "straight", "length": 80}, {"type": "arc", "radius": radius, "angle_deg": 90, "turn": "left"},
            {"type": "straight", "length": 80}]


def test_preview_foresees_look_ahead_trackers_leaving_a_tight_curve_at_speed(tmp_path):
    sc = _road(tmp_path, "tight", _curve(30.0), 38)  # R 30 m at 38 km/h: 3.7 m/s^2, a step into the arc
    pv = Preview(sc.hdmap, V)
    entry = 80.0
    for name in ("pp-vision", "pp-gps"):
        assert pv.fail_distance(name, entry - 20.0, 0.1) < 20.0 + 30.0 * math.pi / 2  # leaves it within the arc
    assert pv.fail_distance("stanley-gps", 0.0, 0.1) == math.inf  # Stanley holds it (as the paper's roundabout)


def test_preview_keeps_every_tracker_on_a_gentle_road(tmp_path):
    sc = _road(tmp_path, "gentle", _curve(300.0), 40)
    pv = Preview(sc.hdmap, V)
    for name in ("pp-vision", "pp-gps", "stanley-gps"):
        assert pv.fail_distance(name, 0.0, 0.1) == math.inf
        assert np.nanmin(pv.room[name]) > 0.3


def test_preview_foresees_stanley_oscillating_on_a_fast_straight_not_a_slow_one(tmp_path):
    road = [{"type": "straight", "length": 600}]
    fast = Preview(_road(tmp_path, "fast", road, 90, width=3.0).hdmap, V, trackers=("stanley-gps",))
    slow = Preview(_road(tmp_path, "slow", road, 30, width=3.0).hdmap, V, trackers=("stanley-gps",))
    assert fast.fail_distance("stanley-gps", 0.0, 0.1) < math.inf
    assert slow.fail_distance("stanley-gps", 0.0, 0.1) == math.inf


def test_fail_distance_counts_to_the_first_station_below_the_threshold(tmp_path):
    sc = _road(tmp_path, "fd", _curve(300.0), 40)
    pv = Preview(sc.hdmap, V, trackers=("pp-gps",))
    room = np.ones(pv.n_grid)
    room[150] = 0.05
    table = distances_to_bad(room, 0.1, pv.p.grid)
    assert (table[100], table[150], table[151]) == (50.0, 0.0, math.inf)
    for g in (0, 37, pv.n_grid - 1):  # the preview reads its own rollout the same way
        bad = [k for k in range(g, pv.n_grid) if pv.room["pp-gps"][k] < 0.1]
        expected = (bad[0] - g) * pv.p.grid if bad else math.inf
        assert pv.fail_distance("pp-gps", g * pv.p.grid, 0.1) == expected


# --- dead reckoning on constructed observations ---

def _straight_map(tmp_path):
    return _road(tmp_path, "dr", [{"type": "straight", "length": 400}], 36)


def _obs(t, x, y, yaw, v, gnss_ok=True, lanes=None, imu_yaw=None):
    ax, ay = x + math.cos(yaw) * V.gnss_x, y + math.sin(yaw) * V.gnss_x
    fix = GnssFix(time_of_day=t, lat=35.7, lon=128.45, quality=4 if gnss_ok else 1, hdop=0.8 if gnss_ok else 5.0,
                  satellites=12, stamp=t, utm=(ax, ay))
    imu = ImuSample(stamp=t, yaw=yaw if imu_yaw is None else imu_yaw, yaw_rate=0.0)
    return Observation(t=t, speed=v, gnss=fix, imu=imu, lanes=lanes)


def _started(tmp_path):
    """A filter on a straight road that has taken one RTK fix at its start, and that start pose."""
    sc = _straight_map(tmp_path)
    r = sc.hdmap.route
    x0, y0, yaw = float(r.x[0]), float(r.y[0]), float(r.yaw[0])
    dr = DeadReckoning(sc.hdmap, V.gnss_x, sc.utm_zone, V.rear_slip_gain)
    dr.update(_obs(0.0, x0, y0, yaw, 10.0), True, False)
    return dr, x0, y0, yaw


def _lanes(stamp, offset):
    return SimpleNamespace(stamp=stamp, offset_at_vehicle=offset, source="both", path=np.zeros((31, 2)),
                           lane_reliability=1)


def test_dead_reckoning_is_the_gnss_pose_while_gps_is_reliable_then_carries_on(tmp_path):
    sc = _straight_map(tmp_path)
    r = sc.hdmap.route
    x0, y0, yaw = float(r.x[0]), float(r.y[0]), float(r.yaw[0])
    dr = DeadReckoning(sc.hdmap, V.gnss_x, sc.utm_zone, V.rear_slip_gain)
    v, dt = 10.0, 0.05
    for k in range(40):  # 2 s of RTK fixed
        t = k * dt
        obs = _obs(t, x0 + v * t * math.cos(yaw), y0 + v * t * math.sin(yaw), yaw, v)
        dr.update(obs, True, False)
        assert dr.source == "gnss" and dr.pose(obs) == gnss_pose(obs, V.gnss_x, sc.utm_zone, LocalizationParams())
    sigmas = []
    for k in range(40, 240):  # 10 s (100 m) without GNSS, no lanes
        t = k * dt
        obs = _obs(t, x0 + v * t * math.cos(yaw), y0 + v * t * math.sin(yaw), yaw, v, gnss_ok=False)
        dr.update(obs, False, False)
        sigmas.append(dr.sigma)
    pose = dr.pose(obs)
    truth = (x0 + v * t * math.cos(yaw), y0 + v * t * math.sin(yaw))
    assert dr.source == "dead reckoning" and dr.trusted
    assert math.hypot(pose.x - truth[0], pose.y - truth[1]) < 0.05  # a perfect IMU and odometry: no drift
    assert all(b >= a for a, b in zip(sigmas, sigmas[1:], strict=False))  # uncertainty only grows
    assert sigmas[-1] > 3 * sigmas[0]


def test_dead_reckoning_loses_trust_and_says_why(tmp_path):
    dr, x0, y0, yaw = _started(tmp_path)
    t, obs = 0.0, None
    while dr.trusted and t < 200.0:
        t += 0.05
        obs = _obs(t, x0 + 10 * t * math.cos(yaw), y0 + 10 * t * math.sin(yaw), yaw, 10.0, gnss_ok=False)
        dr.update(obs, False, False)
    assert not dr.trusted and t < 200.0
    with pytest.raises(ObservationError, match="dead-reckoned pose not trusted"):
        dr.pose(obs)


def test_the_time_limit_can_count_from_the_last_position_measured_not_the_last_rtk_fix(tmp_path):
    sc = _road(tmp_path, "dr", [{"type": "straight", "length": 1200}], 36)
    r = sc.hdmap.route
    x0, y0, yaw = float(r.x[0]), float(r.y[0]), float(r.yaw[0])
    trust = {}
    for from_position in (False, True):
        dr = DeadReckoning(sc.hdmap, V.gnss_x, sc.utm_zone, V.rear_slip_gain,
                           params=DeadReckoningParams(time_from_position=from_position))
        for k in range(int(100 / 0.05)):  # one RTK fix, then 100 s on the lane alone
            t, v = k * 0.05, 10.0
            obs = _obs(t, x0 + v * t * math.cos(yaw), y0 + v * t * math.sin(yaw), yaw, v, gnss_ok=k == 0,
                       lanes=None if k == 0 else _lanes(t, 0.0))
            dr.update(obs, k == 0, k > 0)
        trust[from_position] = dr.trusted
    assert trust == {False: False, True: True}  # max_time (90 s) since the last RTK fix / since the lane


def test_vision_corrects_the_lateral_drift_and_an_outlier_is_not_believed(tmp_path):
    dr, x0, y0, yaw = _started(tmp_path)
    bias = math.radians(0.5)  # the IMU reads 0.5 deg too far left: the dead-reckoned pose drifts left
    t = 0.0
    for _ in range(600):
        t += 0.05
        truth = (x0 + 10 * t * math.cos(yaw), y0 + 10 * t * math.sin(yaw))
        obs = _obs(t, *truth, yaw, 10.0, gnss_ok=False, lanes=_lanes(t, 0.0), imu_yaw=yaw + bias)
        dr.update(obs, False, True)  # the car is centred in its lane: the vision offset is 0
    pose = dr.pose(obs)
    across = -(pose.x - truth[0]) * math.sin(yaw) + (pose.y - truth[1]) * math.cos(yaw)
    assert abs(across) < 0.05  # 300 m at 0.5 deg would be 2.6 m without the vision path
    assert dr.trusted
    before = (dr.z[0], dr.z[1])
    dr.update(_obs(t + 0.05, *truth, yaw, 10.0, gnss_ok=False, lanes=_lanes(t + 0.05, 1.5)), False, True)
    assert math.hypot(dr.z[0] - before[0], dr.z[1] - before[1]) < 0.6  # a 1.5 m jump is gated out


def _fits(stamp, left=None, right=None):
    """A lane measurement with per-line fits: (y at the car [m], where the line's fit starts [m]) for the
    ego lane's left and right lines (None: not seen); its path and offset are the pipeline's midpoint."""
    from hybridtrack.lanes.pipeline import LaneFit, LaneResult

    def fit(label, line):
        if line is None:
            return LaneFit(label=label, present=False)
        return LaneFit(label=label, present=True, degree=1, coefficients=(line[0], 0.0, 0.0, 0.0),
                       span=(line[1], 29.9))

    mid = 0.5 * (left[0] + right[0]) if left and right else None
    return LaneResult(path=np.zeros((31, 2)), lane_reliability=1, offset_at_vehicle=mid, stamp=stamp,
                      lanes=(fit(1, None), fit(2, left), fit(3, right), fit(4, None)), lane_width=3.5,
                      source="both" if mid is not None else "right")


def _drifted(tmp_path, seconds=10.0, bias_deg=0.3):
    """A filter that dead-reckoned ``seconds`` at 10 m/s with a biased IMU (it drifted left), the truth
    at the end, and the pose's error across the road."""
    dr, x0, y0, yaw = _started(tmp_path)
    t = 0.0
    while t < seconds:
        t += 0.05
        truth = (x0 + 10 * t * math.cos(yaw), y0 + 10 * t * math.sin(yaw))
        dr.update(_obs(t, *truth, yaw, 10.0, gnss_ok=False, imu_yaw=yaw + math.radians(bias_deg)), False, False)

    def across():
        return -(dr.z[0] - truth[0]) * math.sin(yaw) + (dr.z[1] - truth[1]) * math.cos(yaw)
    return dr, t, truth, yaw, across


def test_dead_reckoning_takes_the_lane_offset_only_from_lines_seen_near_the_car(tmp_path):
    dr, t, truth, yaw, across = _drifted(tmp_path)
    assert across() > 0.3  # 100 m at 0.3 deg
    # the left line is seen only from 23 m on (where paint resumes): its fit's value at the car is an
    # extrapolation over 20 m (here 2 m off), and the pipeline's two-line offset with it is wrong;
    # the right line, seen from the nearest ground, gives the offset with the map's lane width
    lanes = _fits(t + 0.05, left=(3.75, 23.0), right=(-1.75, 5.5))
    dr.update(_obs(t + 0.05, *truth, yaw, 10.0, gnss_ok=False, lanes=lanes), False, True)
    assert abs(across()) < 0.1


def test_two_lines_that_do_not_make_the_maps_lane_width_are_not_believed(tmp_path):
    dr, t, truth, yaw, across = _drifted(tmp_path)
    before = across()
    lanes = _fits(t + 0.05, left=(2.35, 5.5), right=(-1.75, 5.5))  # 4.1 m apart on a 3.5 m lane
    dr.update(_obs(t + 0.05, *truth, yaw, 10.0, gnss_ok=False, lanes=lanes), False, True)
    assert abs(across() - before) < 0.01  # only the prediction's 5 mm
    lanes = _fits(t + 0.1, left=(1.8, 5.5), right=(-1.75, 5.5))  # within 0.3 m: both are the ego lane's
    dr.update(_obs(t + 0.1, *truth, yaw, 10.0, gnss_ok=False, lanes=lanes), False, True)
    assert abs(across()) < 0.1


def test_a_curve_in_view_keeps_the_lane_offset_out_of_dead_reckoning(tmp_path):
    sc = _road(tmp_path, "dr-curve", _curve(40.0), 36)  # 80 m straight, then a 40 m radius
    r = sc.hdmap.route
    x0, y0, yaw = float(r.x[0]), float(r.y[0]), float(r.yaw[0])
    moved = {}
    for s_at in (45.0, 55.0):  # the curve 35 m ahead (out of the top view), then 25 m (in it)
        dr = DeadReckoning(sc.hdmap, V.gnss_x, sc.utm_zone, V.rear_slip_gain)
        dr.update(_obs(0.0, x0, y0, yaw, 10.0), True, False)
        t = 0.0
        while 10 * t < s_at:
            t += 0.05
            dr.update(_obs(t, x0 + 10 * t, y0, yaw, 10.0, gnss_ok=False), False, False)
        y_before = dr.z[1]
        lanes = _fits(t + 0.05, (1.95, 5.5), (-1.55, 5.5))  # the lines say: 0.2 m right of the centre
        dr.update(_obs(t + 0.05, x0 + 10 * (t + 0.05), y0, yaw, 10.0, gnss_ok=False, lanes=lanes), False, True)
        moved[s_at] = dr.z[1] - y_before
    assert moved[45.0] < -0.1 and abs(moved[55.0]) < 1e-6


def test_dead_reckoning_knows_the_slip_that_the_roads_bank_makes(tmp_path):
    data = {"name": "banked", "origin": {"lat": 35.70, "lon": 128.45, "heading_deg": 0.0},
            "lanes": {"width": 3.5, "same_direction": 1, "opposing": 1, "ego": 1},
            "road": [{"type": "straight", "length": 400}], "speed": [{"from": 0, "kmh": 36}],
            "bank": [{"from": 0, "to": 400, "deg": -4.65}]}
    path = tmp_path / "banked.yaml"
    path.write_text(yaml.safe_dump(data))
    sc = load_scenario(path)
    r = sc.hdmap.route
    x0, y0, yaw = float(r.x[0]), float(r.y[0]), float(r.yaw[0])
    # on a straight banked road the tyres hold the car against gravity's pull down the bank: the rear
    # axle's course is its heading less the slip that force makes, so the car points that much uphill
    slip = V.rear_slip_gain * -9.81 * math.sin(math.radians(-4.65))
    assert math.degrees(abs(slip)) > 0.2
    dr = DeadReckoning(sc.hdmap, V.gnss_x, sc.utm_zone, V.rear_slip_gain)
    dr.update(_obs(0.0, x0, y0, yaw + slip, 10.0), True, False)
    t = 0.0
    while t < 10.0:  # 100 m without GNSS
        t += 0.05
        dr.update(_obs(t, x0 + 10 * t, y0, yaw + slip, 10.0, gnss_ok=False), False, False)
    assert abs(dr.z[1] - y0) < 0.05  # along the road: without the bank, 0.4 m off it


@pytest.mark.parametrize("lever", [V.cg_to_rear, 0.0])
def test_dead_reckoning_moves_the_rear_axle_slower_than_the_body_in_a_tight_turn(tmp_path, lever):
    sc = _road(tmp_path, "hairpin", [{"type": "arc", "radius": 12.5, "angle_deg": 150, "turn": "left"},
                                     {"type": "straight", "length": 60}], 18)
    hd = sc.hdmap
    r = hd.route
    v_rear = 5.0
    rate = v_rear / 12.5
    v_body = math.hypot(v_rear, V.cg_to_rear * rate)  # what the wheel speed says: the body's speed
    slip = V.rear_slip_gain * v_body * rate  # the IMU yaw is the rear axle's course plus the slip the filter models

    x0, y0, yaw0 = float(r.x[0]), float(r.y[0]), float(r.yaw[0])

    def pose_at(s):  # on the arc, exactly (the route's samples are 0.1 m apart)
        a = yaw0 + s / 12.5
        return x0 + 12.5 * (math.sin(a) - math.sin(yaw0)), y0 - 12.5 * (math.cos(a) - math.cos(yaw0)), a

    def obs(t, gnss_ok):
        x, y, yaw = pose_at(v_rear * t)
        fix = GnssFix(time_of_day=t, lat=35.7, lon=128.45, quality=4 if gnss_ok else 1, hdop=0.8 if gnss_ok else 5.0,
                      satellites=12, stamp=t, utm=(x + math.cos(yaw + slip) * V.gnss_x,
                                                   y + math.sin(yaw + slip) * V.gnss_x))
        return Observation(t=t, speed=v_body, gnss=fix, imu=ImuSample(stamp=t, yaw=yaw + slip, yaw_rate=rate))

    dr = DeadReckoning(hd, V.gnss_x, sc.utm_zone, V.rear_slip_gain, cg_to_rear=lever)
    dr.update(obs(0.0, True), True, False)
    t = 0.0
    while v_rear * t < 30.0:  # 140 deg round the hairpin without GNSS
        t += 0.05
        dr.update(obs(t, False), False, False)
    x, y, _ = pose_at(v_rear * t)
    error = math.hypot(dr.z[0] - x, dr.z[1] - y)
    if lever:
        assert error < 0.02
    else:  # taking the body's speed for the rear axle's: 0.7 % too fast, carried across by the turn
        assert error > 0.1


def test_the_edge_stop_allows_for_the_room_a_car_on_the_route_itself_keeps(tmp_path):
    from hybridtrack.trackers.localization import Pose

    road = [{"type": "straight", "length": 30}, {"type": "arc", "radius": 15.0, "angle_deg": 150, "turn": "left"},
            {"type": "straight", "length": 40}]
    sc = _road(tmp_path, "narrow-hairpin", road, 18, width=2.8)
    hybrid = Hybrid(V, sc.hdmap, IMPROVED)
    s = 30.0 + 15.0 * math.radians(75)  # halfway round
    hybrid.trackers["pp-gps"].reset(0.0, s)  # matched there
    x, y, yaw = sc.hdmap.pose_at(s)
    footprint = np.array(V.footprint())
    on_route = -max(sc.hdmap.corridor_excess(x, y, yaw, footprint, s))
    assert 0.0 < on_route < IMPROVED.edge_stop  # a narrow lane in a tight turn: the front corner swings out
    room, margin, _ = hybrid._edge_room(None, Pose(x, y, yaw, 5.0), False)
    assert room == pytest.approx(on_route) and margin == pytest.approx(0.5 * on_route)  # on the route: clear
    x, y, _ = sc.hdmap.pose_at(s, lateral=-0.7 * on_route)  # towards the outer (right) limit
    room, margin, side = hybrid._edge_room(None, Pose(x, y, yaw, 5.0), False)
    assert room < margin and side == "right"


def _edge_watch(tmp_path, lateral_of_t):
    """The edge stop watching a car in a 2.8 m lane on a straight for 1.5 s, its pose (RTK) at
    ``lateral_of_t(t)`` [m] right of the centre: (why it brakes or None, why pp-vision would hand over or None)."""
    from hybridtrack.trackers.localization import Pose

    sc = _road(tmp_path, "narrow-straight", [{"type": "straight", "length": 200}], 40, width=2.8)
    hybrid = Hybrid(V, sc.hdmap, IMPROVED)
    hybrid.trackers["pp-gps"].reset(0.0, 50.0)
    obs = SimpleNamespace(t=0.0)
    for k in range(31):
        obs.t = 0.05 * k
        x, y, yaw = sc.hdmap.pose_at(50.0 + 11.0 * obs.t, lateral=-lateral_of_t(obs.t))
        hybrid._watch_edge(obs, Pose(x, y, yaw, 11.0), False)
    braking = hybrid._edge[1] if hybrid._edge is not None and obs.t <= hybrid._edge[0] else None
    near = hybrid._near[1] if hybrid._near is not None and obs.t <= hybrid._near[0] else None
    return braking, near


def test_the_edge_stop_brakes_a_car_closing_in_on_a_limit_not_one_holding_its_distance(tmp_path):
    room_on_route = (2.8 - V.width) / 2  # the footprint's room to either line, centred
    steady = room_on_route - 0.1  # 0.1 m from the right line: inside the 0.15 m margin, not closing
    braking, near = _edge_watch(tmp_path, lambda t: steady)
    assert braking is None and "right limit 0.10 m away" in near  # pp-vision would hand over to Stanley
    braking, near = _edge_watch(tmp_path, lambda t: steady - 0.3 + 0.2 * t)  # 0.2 m/s towards the line
    assert "right limit 0.10 m away, crossing in 0.5 s" in braking and near
    braking, _ = _edge_watch(tmp_path, lambda t: room_on_route - 0.04)  # steady, but under a third of the margin
    assert "right limit 0.04 m away" in braking
    braking, near = _edge_watch(tmp_path, lambda t: 0.0)  # centred
    assert braking is None and near is None


def test_the_lane_measurement_sees_a_heading_error_without_a_lateral_one(tmp_path):
    dr, x0, y0, yaw = _started(tmp_path)
    dr.z[2] = math.radians(1.0)  # the filter believes the IMU reads 1 deg too far left: it heads 1 deg right
    lanes = _fits(0.05, left=(1.75, 5.5), right=(-1.75, 5.5))  # the car centred and straight in its lane
    obs = _obs(0.05, x0 + 0.5, y0, yaw, 10.0, gnss_ok=False, lanes=lanes)
    proj = dr.hdmap.project(x0 + 0.5, y0, 0.5)
    h, innovation = dr._lane_measurement(obs, lanes, proj)
    assert h[2] > 5.0 and innovation < -0.05  # 5.5 m ahead, 1 deg: the lane looks 0.1 m to the right of the map
    before = dr.z[2]
    dr.update(obs, False, True)
    assert abs(dr.z[2]) < abs(before)  # the bias moves towards the truth


def test_dead_reckonings_line_labels_are_the_lane_pipelines():
    from hybridtrack.lanes.pipeline import LANE_NAMES
    from hybridtrack.trackers.localization import LEFT_LINE, RIGHT_LINE

    assert (LANE_NAMES[LEFT_LINE], LANE_NAMES[RIGHT_LINE]) == ("left", "right")


def test_the_forecast_takes_stanley_plus_own_oscillation_factor(tmp_path):
    from dataclasses import replace

    from hybridtrack.observer.preview import PreviewParams

    sc = _road(tmp_path, "fast", [{"type": "straight", "length": 600}], 90)
    base = PreviewParams(stanley="stanley-plus")
    calm = Preview(sc.hdmap, V, replace(base, oscillation_stanley_plus=0.0), trackers=("stanley-gps",))
    wary = Preview(sc.hdmap, V, replace(base, oscillation_stanley_plus=3.0, oscillation_stanley=0.0),
                   trackers=("stanley-gps",))
    assert wary.room["stanley-gps"].min() < calm.room["stanley-gps"].min()


# --- the hybrid's choice ---

class _StubPreview:
    """Fail distances set by hand (the hybrid reads fail_distance, room_ahead and p)."""

    def __init__(self, distances):
        self.d = distances
        self.p = SimpleNamespace(min_ahead=15.0, horizon=2.5)

    def fail_distance(self, name, s, room_min):
        return self.d[name]

    def room_ahead(self, name, s):
        return 1.0 if self.d[name] == math.inf else 0.0


def _choose(distances, gps_ok, dr_ok, complex_road, lanes_ok):
    return choose(gps_ok, dr_ok, complex_road, lanes_ok, _StubPreview(distances), station=50.0, speed=10.0)


def test_the_table_choice_stands_while_it_is_predicted_to_hold():
    assert _choose({"pp-vision": math.inf, "pp-gps": 5.0, "stanley-gps": math.inf}, True, False, False, True)[0] \
        == "pp-vision"


def test_a_tracker_predicted_to_fail_gives_way_to_the_one_that_lasts_longest():
    wanted, why = _choose({"pp-vision": 10.0, "pp-gps": 20.0, "stanley-gps": math.inf}, True, False, False, True)
    assert wanted == "stanley-gps" and "pp-vision leaves its lane in 10 m" in why
    # within the horizon (25 m at 10 m/s) but the others fail sooner: the table's choice stands
    assert _choose({"pp-vision": 10.0, "pp-gps": 5.0, "stanley-gps": 8.0}, True, False, False, True)[0] == "pp-vision"
    assert choose(True, False, False, True, None, 50.0, 10.0)[0] == "pp-vision"  # no foresight: Table 3


def test_without_gps_or_trusted_dead_reckoning_only_pp_vision_is_usable():
    d = {"pp-vision": 10.0, "pp-gps": math.inf, "stanley-gps": math.inf}
    assert _choose(d, False, False, False, True)[0] == "pp-vision"
    assert _choose(d, False, True, False, True)[0] in ("pp-gps", "stanley-gps")  # dead reckoning stands in


def test_dead_reckoning_stands_in_for_gps_where_the_vision_path_is_lost():
    d = dict.fromkeys(("pp-vision", "pp-gps", "stanley-gps"), math.inf)
    wanted, why = _choose(d, False, True, False, False)
    assert wanted == "pp-gps" and "dead-reckoning" in why
    assert _choose(d, False, True, True, False)[0] == "stanley-gps"  # complex road ahead


def test_stanley_can_fill_table_3s_gps_pure_pursuit_row():
    d = dict.fromkeys(("pp-vision", "pp-gps", "stanley-gps"), math.inf)
    pv = _StubPreview(d)
    assert choose(True, False, False, False, pv, 50.0, 10.0, gps_row="stanley-gps")[0] == "stanley-gps"
    assert choose(False, True, False, False, pv, 50.0, 10.0, gps_row="stanley-gps")[0] == "stanley-gps"
    assert choose(True, False, False, True, pv, 50.0, 10.0, gps_row="stanley-gps")[0] == "pp-vision"
    # the foresight does not hand control to the GPS Pure pursuit either
    d = {"pp-vision": 10.0, "pp-gps": math.inf, "stanley-gps": 12.0}
    assert _choose(d, True, False, False, True)[0] == "pp-gps"
    assert choose(True, False, False, True, _StubPreview(d), 50.0, 10.0, gps_row="stanley-gps")[0] == "stanley-gps"


def test_an_unknown_gps_row_is_refused(tmp_path):
    from dataclasses import replace

    from hybridtrack.errors import HybridtrackError

    sc = _straight_map(tmp_path)
    with pytest.raises(HybridtrackError, match="gps_row must be pp-gps or stanley-gps"):
        Hybrid(V, sc.hdmap, replace(IMPROVED, gps_row="mpc-gps"))


def test_a_bumpless_switch_keeps_a_gps_trackers_map_match_where_the_road_crosses_itself(tmp_path):
    road = [{"type": "straight", "length": 100}, {"type": "arc", "radius": 30, "angle_deg": 270, "turn": "left"},
            {"type": "straight", "length": 80}]  # the last straight crosses the first one
    sc = _road(tmp_path, "loop", road, 30)
    r = sc.hdmap.route
    first, second = np.flatnonzero(r.s < 150.0), np.flatnonzero(r.s > 200.0)
    d = np.hypot(r.x[first][:, None] - r.x[second][None, :], r.y[first][:, None] - r.y[second][None, :])
    a, b = np.unravel_index(np.argmin(d), d.shape)
    i, s2 = first[a], float(r.s[second[b]])
    yaw = float(r.yaw[i])
    # on the first pass, 0.3 m left of its centre line: nearer to the crossing branch than to its own
    x, y = float(r.x[i]) - 0.3 * math.sin(yaw), float(r.y[i]) + 0.3 * math.cos(yaw)
    hyb = Hybrid(V, sc.hdmap, IMPROVED, "hybrid")
    pp = hyb.trackers["pp-gps"]

    def command(t, x, y):  # pp-gps in the hybrid: its pose from the dead-reckoning filter
        obs = _obs(t, x, y, yaw, 8.0)
        hyb.dr.update(obs, True, False)
        return pp.command(obs)

    command(0.0, x - 2.0 * math.cos(yaw), y - 2.0 * math.sin(yaw))  # matched 2 m before
    pp.reset(0.0, pp.station)  # as the bumpless hand-over restarts it: the map match goes on
    cmd = command(0.25, x, y)
    assert pp.station == pytest.approx(float(r.s[i]), abs=1.0)
    assert cmd.steer is not None and math.isfinite(cmd.steer)
    pp.reset()  # a tracker reset from scratch matches the nearest branch: the one crossing
    with pytest.raises(PathError):
        command(0.5, x, y)
    assert pp.station == pytest.approx(s2, abs=2.0)


def test_map_agreement_refuses_a_vision_path_that_points_elsewhere_than_the_map(tmp_path):
    sc = _straight_map(tmp_path)
    r = sc.hdmap.route
    i = sc.hdmap.index(100.0)
    yaw = float(r.yaw[i])
    pose = SimpleNamespace(x=float(r.x[i]), y=float(r.y[i]), yaw=yaw)  # on the lane centre, along the road

    def agrees(offset, reach=30.0, station=None):  # hybrid's map_agreement: 0.5 m, 10 m ahead
        path = np.column_stack([np.linspace(3.0, reach, 31), np.full(31, offset)])
        lanes = SimpleNamespace(stamp=1.0, path=path, source="both", lane_reliability=1, offset_at_vehicle=offset)
        return agrees_with_map(lanes, 1.0, 10.0, sc.hdmap, station, pose, IMPROVED.map_agreement)

    assert agrees(0.0) and agrees(0.45) and agrees(-0.45)
    assert not agrees(0.6) and not agrees(-3.5)  # half a lane off, or the next lane's centre
    assert agrees(-3.5, reach=8.0)  # a path that ends before 10 m: nothing to compare
    assert agrees(0.0, station=100.0) and not agrees(0.6, station=100.0)  # read at the matched station
    one = SimpleNamespace(stamp=1.0, path=np.zeros((1, 2)), source="none", lane_reliability=1, offset_at_vehicle=0.0)
    assert not agrees_with_map(one, 1.0, 0.0, sc.hdmap, None, pose, 0.5)  # no path (a ZeroDivisionError: deep fuzz)


def test_dead_reckoning_without_a_fresh_imu_sample_is_a_typed_error_not_a_crash(tmp_path):
    dr, x0, y0, yaw = _started(tmp_path)
    obs = _obs(0.05, x0 + 0.5, y0, yaw, 10.0, gnss_ok=False)
    dr.update(obs, False, False)
    assert dr.trusted
    for imu in (None, ImuSample(stamp=-5.0, yaw=yaw, yaw_rate=0.0)):  # missing, then 5 s old
        late = Observation(t=0.1, speed=10.0, gnss=obs.gnss, imu=imu, lanes=None)
        dr.update(late, False, False)
        with pytest.raises(ObservationError, match="no fresh IMU sample"):
            dr.pose(late)


def test_the_dead_reckoned_pose_carries_the_heading_not_the_slipping_course(tmp_path):
    """In a turn the rear axle's course differs from the heading by the slip angle: the filter moves
    along the course, but the pose the trackers steer on has the heading, as ``gnss_pose`` does (a
    Stanley fed the course saw a heading error that followed its own yaw rate, and oscillated)."""
    dr, x0, y0, yaw = _started(tmp_path)
    obs = _obs(0.05, x0 + 0.5 * math.cos(yaw), y0 + 0.5 * math.sin(yaw), yaw, 10.0, gnss_ok=False)
    turning = Observation(t=obs.t, speed=obs.speed, gnss=obs.gnss, imu=ImuSample(stamp=obs.t, yaw=yaw, yaw_rate=0.3))
    dr.update(turning, False, False)
    pose = dr.pose(turning)
    assert V.rear_slip_gain > 0.0
    assert pose.yaw == pytest.approx(yaw - dr.z[2], abs=1e-12)  # the IMU yaw less the learned bias
    slip = V.rear_slip_gain * 10.0 * 0.3
    assert abs(pose.yaw - (yaw - slip)) > 0.5 * slip


def test_dead_reckoning_takes_a_non_finite_yaw_rate_as_no_imu_sample(tmp_path):
    dr, x0, y0, yaw = _started(tmp_path)  # (found by tests/fuzz at 10^4 cases: math domain error)
    for rate in (math.inf, math.nan):
        bad = Observation(t=0.05, speed=10.0, gnss=None, imu=ImuSample(stamp=0.05, yaw=yaw, yaw_rate=rate))
        dr.update(bad, False, False)
        with pytest.raises(ObservationError, match="no fresh IMU sample"):
            dr.pose(bad)


def _float_drive(tmp_path, float_error):
    """A filter (float fixes on) that dead-reckons 30 s at 10 m/s on a straight with its IMU 0.3 deg
    off, RTK float all the while, the float fixes ``float_error(t)`` [m] left of the truth: its error
    across the road at the end, and how many float fixes corrected it."""
    from dataclasses import replace as _replace

    sc = _straight_map(tmp_path)
    r = sc.hdmap.route
    x0, y0, yaw = float(r.x[0]), float(r.y[0]), float(r.yaw[0])
    dr = DeadReckoning(sc.hdmap, V.gnss_x, sc.utm_zone, V.rear_slip_gain,
                       params=_replace(DeadReckoningParams(), weak_fixes=True, float_fixes=True))
    dr.update(_obs(0.0, x0, y0, yaw, 10.0), True, False)
    used, t, rng = 0, 0.0, np.random.default_rng(0)
    while t < 30.0:
        t = round(t + 0.1, 6)
        x, y = x0 + 10 * t * math.cos(yaw), y0 + 10 * t * math.sin(yaw)
        off = float_error(t) + rng.normal(0.0, 0.1)
        obs = _obs(t, x - off * math.sin(yaw), y + off * math.cos(yaw), yaw, 10.0, imu_yaw=yaw + math.radians(0.3))
        obs = _replace(obs, gnss=_replace(obs.gnss, quality=5, hdop=1.0))  # RTK float
        before = dr._float_t
        dr.update(obs, False, False)
        used += dr._float_t != before
    return -(dr.z[0] - x) * math.sin(yaw) + (dr.z[1] - y) * math.cos(yaw), used


def test_dead_reckoning_takes_a_converged_rtk_float_not_a_drifting_one(tmp_path):
    error, used = _float_drive(tmp_path, lambda t: 0.0)  # converged: scattered about the truth
    assert used >= 20 and abs(error) < 0.3  # without it: 300 m at 0.3 deg is 1.6 m
    error, used = _float_drive(tmp_path, lambda t: 0.2 * t)  # drifting at 0.2 m/s: never taken
    assert used == 0 and error > 1.0

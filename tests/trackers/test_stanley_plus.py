"""stanley-plus: the full Stanley's terms, each doing what it is for, and bad input refused."""

import math
from dataclasses import replace

import numpy as np
import pytest

from hybridtrack.errors import HybridtrackError, ObservationError
from hybridtrack.metrics import summarize
from hybridtrack.observer.hybrid import IMPROVED, PAPER, Hybrid, stanley_for
from hybridtrack.sim import simulate
from hybridtrack.trackers import Observation, make_tracker
from hybridtrack.trackers.stanley_plus import ONE_GAIN, STANLEY_PLUS, StanleyPlusGps, StanleyPlusParams
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR
from tests.trackers import roads

RADIUS = 40.0


@pytest.fixture(scope="module")
def circle():
    """A straight run-in, then a left arc of 40 m radius (constant curvature)."""
    return roads.bend("circle", RADIUS, 170, before=60)


def _on_circle(hd, s: float):
    """The rear axle on the route at station s, tangent to it, and the route's rows from there."""
    i = hd.index(s)
    r = hd.route
    rows, lo = hd.waypoints(s, 30)
    return rows, lo, float(r.x[i]), float(r.y[i]), float(r.yaw[i])


def test_on_the_circle_it_steers_the_steady_state_angle(circle):
    """Rear axle on the arc and tangent to it: no error to steer against, the command is the
    kinematic angle plus the front tyres' slip (the L^2 kappa / 2 of the front axle outside the
    arc is geometry, not an error)."""
    hd = circle.hdmap
    v = 30 / 3.6
    trk = StanleyPlusGps(CAR, hd, StanleyPlusParams(k_yaw=0.0, delay=0.0))
    s = 60.0 + RADIUS * math.radians(80)  # in the middle of the arc
    rows, lo, x, y, yaw = _on_circle(hd, s)
    steer = trk.steer_window(rows, lo, lo + 30, x, y, yaw, v, v / RADIUS, s)
    kappa = 1.0 / RADIUS
    expected = math.atan(CAR.wheelbase * kappa) + (CAR.understeer_gradient + CAR.rear_slip_gain) * v * v * kappa
    assert steer == pytest.approx(expected, abs=math.radians(0.15))
    plain = StanleyPlusGps(CAR, hd, StanleyPlusParams(k_yaw=0.0, delay=0.0, feedforward=False))
    assert plain.steer_window(rows, lo, lo + 30, x, y, yaw, v, v / RADIUS, s) == pytest.approx(
        math.atan(CAR.wheelbase * kappa), abs=math.radians(0.15))


def test_yaw_rate_damping_steers_against_a_yaw_rate_above_the_paths(circle):
    hd = circle.hdmap
    v = 30 / 3.6
    trk = StanleyPlusGps(CAR, hd, StanleyPlusParams(k_yaw=0.1, delay=0.0))
    s = 60.0 + RADIUS * math.radians(80)
    rows, lo, x, y, yaw = _on_circle(hd, s)
    matched = trk.steer_window(rows, lo, lo + 30, x, y, yaw, v, v / RADIUS, s)
    too_fast = trk.steer_window(rows, lo, lo + 30, x, y, yaw, v, v / RADIUS + 0.2, s)
    assert too_fast == pytest.approx(matched - 0.1 * 0.2, abs=1e-9)


def test_the_delay_compensation_turns_in_before_a_curve(circle):
    """Just before the arc, a command predicted 0.3 s ahead already steers into it."""
    hd = circle.hdmap
    v = 30 / 3.6
    s = 60.0 - CAR.wheelbase - 1.0  # the front axle a metre before the arc
    rows, lo, x, y, yaw = _on_circle(hd, s)
    now = StanleyPlusGps(CAR, hd, StanleyPlusParams(k_yaw=0.0, delay=0.0)).steer_window(
        rows, lo, lo + 30, x, y, yaw, v, 0.0, s)
    ahead = StanleyPlusGps(CAR, hd, StanleyPlusParams(k_yaw=0.0, delay=0.3)).steer_window(
        rows, lo, lo + 30, x, y, yaw, v, 0.0, s)
    assert ahead > now + math.radians(0.5)


@pytest.mark.parametrize(("radius", "tol_deg"), [(40.0, 0.02), (6.0, 0.5)])
def test_the_preview_changes_nothing_on_one_arc(radius, tol_deg):
    """On one arc the heading term's turn of the path equals the kinematic angle it is replaced by,
    atan(L kappa), up to the resampled path's own geometry (0.4 deg at a 6 m radius; taking it
    as L kappa would be 1.5 deg off there)."""
    hd = roads.bend("arc", radius, 170, before=60, kmh=10 if radius < 10 else 30).hdmap
    v = (10 if radius < 10 else 30) / 3.6
    s = float(hd.route.s[hd.index(60.0 + radius * math.radians(80))])
    rows, lo, x, y, yaw = _on_circle(hd, s)
    on, off = (StanleyPlusGps(CAR, hd, StanleyPlusParams(preview=pv)).steer_window(
        rows, lo, lo + 30, x, y, yaw, v, v / radius, s) for pv in (0.35, None))
    assert on == pytest.approx(off, abs=math.radians(tol_deg))


def test_the_preview_swings_the_steering_before_a_reversal_of_curvature():
    """A right arc straight into a left one (a roundabout's entry into its ring), the rear axle on
    the path 1 m before the reversal: the heading term alone (the path's turn over the wheelbase)
    has swung less than half way to the left arc's kinematic angle atan(L / R), the previewed
    one (0.35 s ahead: 0.04-0.88 m past the reversal) most of the way."""
    radius = 15.0
    sc = roads.road("reversal", [{"type": "straight", "length": 40},
                                 {"type": "arc", "radius": radius, "angle_deg": 60, "turn": "right"},
                                 {"type": "arc", "radius": radius, "angle_deg": 60, "turn": "left"},
                                 {"type": "straight", "length": 40}], kmh=15)
    hd = sc.hdmap
    v = 15 / 3.6
    s = 40.0 + radius * math.radians(60) - 1.0
    rows, lo, x, y, yaw = _on_circle(hd, s)
    on, off = (StanleyPlusGps(CAR, hd, StanleyPlusParams(preview=pv, window=0.2, k_yaw=0.0)).steer_window(
        rows, lo, lo + 30, x, y, yaw, v, -v / radius, s) for pv in (0.35, None))
    left = math.atan(CAR.wheelbase / radius)
    assert off < 0.5 * left  # the front axle 1.7 m into the left arc, the rear 1 m before it
    assert on > 0.7 * left and on - off > 0.5 * left


def test_preview_and_window_are_non_negative_times():
    with pytest.raises(ValueError, match="preview"):
        StanleyPlusParams(preview=-0.1)
    with pytest.raises(ValueError, match="window"):
        StanleyPlusParams(window=float("nan"))


def test_closed_loop_it_tracks_the_roundabout_tighter_and_smoother_than_stanley_gps():
    """Issue 16's target at the roundabout: RMSE(steer) at most 0.6 x stanley-gps's (the preview
    of the swings between its arcs), RMSE lateral not above it."""
    ref = simulate("roundabout", "reference", 0)
    plus = summarize(simulate("roundabout", "stanley-plus", 0), ref)
    paper = summarize(simulate("roundabout", "stanley-gps", 0), ref)
    assert plus["success"] and paper["success"]
    assert plus["rmse_lateral_m"] < 0.5 * paper["rmse_lateral_m"]
    assert plus["rmse_steer_deg"] < 0.6 * paper["rmse_steer_deg"]


def test_it_refuses_a_non_finite_yaw_rate(circle):
    from hybridtrack.sensors.imu import ImuSample
    from hybridtrack.sensors.nmea import GnssFix

    trk = make_tracker("stanley-plus", CAR, circle.hdmap)
    assert trk.name == "stanley-plus" and trk.needs == {"gnss", "imu"}

    def obs(yaw_rate, imu_stamp=1.0):  # on the run-in (east of the origin), heading along it, RTK fixed and fresh
        fix = GnssFix(time_of_day=0.0, lat=35.7, lon=128.4502, quality=4, hdop=0.8, satellites=12, stamp=0.95)
        return Observation(t=1.0, speed=5.0, gnss=fix, imu=ImuSample(stamp=imu_stamp, yaw=0.0, yaw_rate=yaw_rate))

    cmd = trk.command(obs(0.0))  # the observation is otherwise good: on the path, next to no steering
    assert cmd.ok and abs(cmd.steer) < math.radians(2.0)
    with pytest.raises(ObservationError, match="finite IMU yaw rate"):
        trk.command(obs(float("nan")))
    # a sample 10 ms old is carried on to now with its yaw rate: an infinite one was a ValueError (deep fuzz)
    with pytest.raises(ObservationError, match="IMU yaw is not finite"):
        trk.command(obs(float("inf"), imu_stamp=0.99))


def _off_the_run_in(v=5.0, quality=4, hdop=0.8):
    """On the circle's run-in, heading along it, 0.3 m left of it (north); the fix fresh."""
    from hybridtrack.sensors.imu import ImuSample
    from hybridtrack.sensors.nmea import GnssFix

    fix = GnssFix(time_of_day=0.0, lat=35.7 + 0.3 / 111_000, lon=128.4502, quality=quality, hdop=hdop, satellites=12,
                  stamp=0.95)
    return Observation(t=1.0, speed=v, gnss=fix, imu=ImuSample(stamp=1.0, yaw=0.0, yaw_rate=0.0))


def test_the_stiffer_cross_track_gain_holds_only_while_the_fix_is_rtk_fixed(circle):
    def steer(params, quality, hdop=0.8):
        return StanleyPlusGps(CAR, circle.hdmap, params).command(_off_the_run_in(quality=quality, hdop=hdop)).steer

    plain, stiff = (StanleyPlusParams(k=0.3, k_rtk=k, walking_gain=None) for k in (None, 1.0))
    assert steer(plain, 4) < 0.0  # left of the path: steer right
    assert steer(stiff, 4) < 2.5 * steer(plain, 4)  # three times the gain: about three times the angle
    assert steer(stiff, 5) == steer(plain, 5)  # RTK float: the gain k
    assert steer(stiff, 4, hdop=4.0) == steer(plain, 4, hdop=4.0)  # RTK fixed on a poor geometry: k too
    one = StanleyPlusGps(CAR, circle.hdmap, stiff)  # one tracker, the quality changing under it: no gain left over
    one.command(_off_the_run_in(quality=4))
    assert one.command(_off_the_run_in(quality=5)).steer == steer(stiff, 5)
    with pytest.raises(ValueError, match="k_rtk"):
        StanleyPlusParams(k_rtk=-1.0)
    with pytest.raises(ValueError, match="k_soft"):
        StanleyPlusParams(k_soft=0.0)


def test_at_walking_pace_the_cross_track_term_steers_at_most_walking_gain_per_metre(circle):
    """k_soft is raised to k / walking_gain (3.7 m/s for 0.7/s and 0.19 rad/m): at 1 m/s the command
    for the same error is (1 + 1) / (3.7 + 1) of the one with k_soft = 1 m/s, at 20 m/s within 12 % of it."""
    def steer(walking_gain, v):
        params = StanleyPlusParams(k_rtk=0.7, walking_gain=walking_gain)
        return StanleyPlusGps(CAR, circle.hdmap, params).command(_off_the_run_in(v)).steer

    soft = 0.7 / 0.19
    assert steer(0.19, 1.0) / steer(None, 1.0) == pytest.approx((1.0 + 1.0) / (soft + 1.0), rel=0.05)
    assert 0.88 < steer(0.19, 20.0) / steer(None, 20.0) < 1.0


def test_the_hybrids_stanley_row(circle):
    assert IMPROVED.stanley == "stanley-plus" and PAPER.stanley == "stanley-gps"
    # one gain, k, as its campaigns ran (no k_rtk, no walking_gain), with its own damping
    assert Hybrid(CAR, circle.hdmap).trackers["stanley-gps"].p == ONE_GAIN
    assert replace(STANLEY_PLUS, k_rtk=None, walking_gain=None, damping=1.0) == ONE_GAIN
    assert isinstance(Hybrid(CAR, circle.hdmap).trackers["stanley-gps"], StanleyPlusGps)
    assert not isinstance(Hybrid(CAR, circle.hdmap, PAPER).trackers["stanley-gps"], StanleyPlusGps)
    with pytest.raises(HybridtrackError, match="stanley-gps or stanley-plus"):
        stanley_for("stanley-mpc", CAR, circle.hdmap)
    assert np.isfinite(Hybrid(CAR, circle.hdmap).preview.room["stanley-gps"]).any()


def test_the_swing_preview_meets_a_slow_ramp_late_and_a_step_as_early_as_the_fixed_preview():
    """``swing_preview``: on a gentle clothoid (0 to 1/60 m over 60 m at 30 km/h: a 2.6 deg swing,
    0.09 s at the rate limit) the preview shrinks to about the actuator's 0.13 s, so at the ramp's
    start it steers less into it than the fixed 0.35 s; a roundabout's 20 deg reversal needs more
    than 0.35 s at the rate limit, so there it is the fixed preview."""
    ramp = roads.road("ramp", [{"type": "straight", "length": 40},
                               {"type": "clothoid", "length": 60, "curvature_start": 0.0, "curvature_end": 1 / 60},
                               {"type": "straight", "length": 40}]).hdmap
    v = 30 / 3.6

    def steer(hd, s, rate, **kw):
        rows, lo, x, y, yaw = _on_circle(hd, s)
        return StanleyPlusGps(CAR, hd, StanleyPlusParams(k_yaw=0.0, **kw)).steer_window(
            rows, lo, lo + 30, x, y, yaw, v, rate, s)

    fixed, swing, short = (steer(ramp, 42.0, 0.0, **kw) for kw in ({}, {"swing_preview": True}, {"preview": 0.13}))
    assert swing < fixed and swing == pytest.approx(short, abs=0.1 * (fixed - short))
    radius = 15.0
    reversal = roads.road("reversal", [{"type": "straight", "length": 40},
                                       {"type": "arc", "radius": radius, "angle_deg": 60, "turn": "right"},
                                       {"type": "arc", "radius": radius, "angle_deg": 60, "turn": "left"},
                                       {"type": "straight", "length": 40}], kmh=15).hdmap
    s = 40.0 + radius * math.radians(60) - 1.0
    assert steer(reversal, s, -v / radius, swing_preview=True) == steer(reversal, s, -v / radius)


@pytest.mark.parametrize("speed_kmh", [10.0, 20.0, 60.0, 100.0])
def test_the_heading_error_is_weighed_to_hold_the_damping_at_speed(circle, speed_kmh):
    """With ``damping`` the rear axle's heading error steers with the weight k_psi = min(1, 2 zeta
    sqrt(k L / v)), which holds the kinematic lateral loop e'' + (v k_psi / L + k) e' + (v k / L) e = 0 at a
    damping ratio of at least zeta; below 4 zeta^2 k L, Hoffmann's weight 1 stays."""
    hd = circle.hdmap
    v = speed_kmh / 3.6
    s = 30.0  # on the straight run-in
    rows, lo, x, y, yaw = _on_circle(hd, s)
    base = StanleyPlusParams(k_yaw=0.0, delay=0.0, feedforward=False, preview=0.35, damping=None)
    zeta = 0.7
    hoffmann = StanleyPlusGps(CAR, hd, base)
    damped = StanleyPlusGps(CAR, hd, replace(base, damping=zeta))
    err = math.radians(0.1)  # the car turned 0.1 deg left of the path, on it
    h = hoffmann.steer_window(rows, lo, lo + 30, x, y, yaw + err, v, 0.0, s, rtk=True)
    d = damped.steer_window(rows, lo, lo + 30, x, y, yaw + err, v, 0.0, s, rtk=True)
    k = base.k_rtk
    k_psi = min(1.0, 2.0 * zeta * math.sqrt(k * CAR.wheelbase / v))
    assert d - h == pytest.approx((k_psi - 1.0) * -err, abs=1e-9)  # only the heading term's weight differs
    if speed_kmh >= 60.0:
        assert k_psi < 0.6  # at highway speed a heading error steers at most 0.6 x as hard
    if speed_kmh <= 10.0:
        assert d == h  # at walking and parking pace the weight is Hoffmann's
    on_path = damped.steer_window(rows, lo, lo + 30, x, y, yaw, v, 0.0, s, rtk=True)
    assert on_path == pytest.approx(hoffmann.steer_window(rows, lo, lo + 30, x, y, yaw, v, 0.0, s, rtk=True))


def test_damping_is_a_positive_ratio():
    with pytest.raises(ValueError, match="damping"):
        StanleyPlusParams(damping=0.0)
    with pytest.raises(ValueError, match="damping"):
        StanleyPlusParams(damping=math.nan)


def test_the_damping_leaves_the_steady_state_on_a_curve_alone(circle):
    """On the arc the rear axle's heading stands turned in by the rear tyres' slip angle g_r v^2 kappa:
    that heading error keeps its weight, so the steady-state steering is Hoffmann's."""
    hd = circle.hdmap
    v = 60 / 3.6
    s = 60.0 + RADIUS * math.radians(80)
    rows, lo, x, y, yaw = _on_circle(hd, s)
    slip = CAR.rear_slip_gain * v * v / RADIUS
    base = StanleyPlusParams(k_yaw=0.0, delay=0.0, damping=None)
    args = (rows, lo, lo + 30, x, y, yaw + slip, v, v / RADIUS, s)
    hoffmann = StanleyPlusGps(CAR, hd, base).steer_window(*args, rtk=True)
    damped = StanleyPlusGps(CAR, hd, replace(base, damping=0.5)).steer_window(*args, rtk=True)
    assert damped == pytest.approx(hoffmann, abs=1e-12)
    off = (rows, lo, lo + 30, x, y, yaw + slip + math.radians(0.2), v, v / RADIUS, s)  # turned further: weighed
    assert abs(StanleyPlusGps(CAR, hd, replace(base, damping=0.5)).steer_window(*off, rtk=True) - damped) < \
        abs(StanleyPlusGps(CAR, hd, base).steer_window(*off, rtk=True) - hoffmann)

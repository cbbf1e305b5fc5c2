import math

import numpy as np
import pytest

from hybridtrack.errors import ObservationError
from hybridtrack.maps.scenario import builtin_names, load_scenario
from hybridtrack.sim import simulate
from hybridtrack.sim.result import SafeState
from hybridtrack.sim.simulator import safe_command
from hybridtrack.trackers import Observation, SteeringCommand


class Scripted:
    """A test tracker: steers ``steer(t)``; None = no command; may raise or return NaN."""

    needs = frozenset()
    rate_hz = 20.0

    def __init__(self, name, steer):
        self.name, self._steer = name, steer

    def reset(self, steer=0.0):
        pass

    def command(self, obs):
        value = self._steer(obs.t)
        if value == "raise":
            raise ObservationError("stale GNSS")
        return SteeringCommand(value, source=self.name)


@pytest.mark.parametrize("name", builtin_names())
def test_reference_driver_succeeds_everywhere(name):
    r = simulate(name, "reference", seed=0)
    assert r.success, r.failure_reason
    assert r.s[-1] >= r.finish_m - 0.5
    assert np.all(np.isfinite(r.steer)) and np.all(np.abs(r.steer) <= r.vehicle.max_steer)
    # a smooth expert: well inside its lane after the first seconds
    assert np.max(np.abs(r.lateral[r.t > 5.0])) < 0.5


def test_same_seed_same_run_bit_for_bit_and_seeds_differ():
    a = simulate("tunnel", "reference", seed=3, shadows=["reference"])
    b = simulate("tunnel", "reference", seed=3, shadows=["reference"])
    for field in ("x", "y", "yaw", "steer", "gnss_hdop", "gnss_quality"):
        assert np.array_equal(getattr(a, field), getattr(b, field), equal_nan=True)
    c = simulate("tunnel", "reference", seed=4)
    assert not np.array_equal(a.gnss_hdop, c.gnss_hdop, equal_nan=True)


def test_sensor_rates_and_gnss_outage_in_the_tunnel():
    r = simulate("tunnel", "reference", seed=0)
    sc = r.scenario
    zone = sc.gnss_zones[0]
    q = r.gnss_quality
    inside = (r.s > zone.start + 10) & (r.s < zone.end)
    assert np.all(q[inside] == 1) and np.all(r.gnss_hdop[inside] > 3)
    assert np.all(q[r.s < zone.start - 5][r.t[r.s < zone.start - 5] > 0.2] == 4)
    after = r.s > zone.end + 3
    assert np.all(q[after] == 5)  # float: RTK needs 10-60 s, longer than the 80 m after the tunnel
    # control cycles of the driving tracker at its rate (50 Hz)
    assert np.allclose(np.diff(r.control_t), 0.02)


def test_no_command_holds_then_stops_never_nan():
    tracker = Scripted("flaky", lambda t: 0.0 if t < 2.0 else None)
    r = simulate("straight", tracker, seed=0)
    # each state in turn, once: tracking, hold, the minimal-risk stop, standing still
    changes = r.safe_state[np.r_[0, np.flatnonzero(np.diff(r.safe_state)) + 1]]
    assert [SafeState(int(c)) for c in changes] == list(SafeState)
    assert r.v[-1] < 0.06  # at a standstill, in its lane
    hold = r.t[r.safe_state == SafeState.HOLD]
    assert hold[0] == pytest.approx(2.0, abs=0.06) and hold[-1] - hold[0] == pytest.approx(1.0, abs=0.07)
    assert not r.success and "minimal-risk" in r.failure_reason
    assert np.all(np.isfinite(r.steer_cmd))


@pytest.mark.parametrize("bad", ["raise", float("nan")])
def test_tracker_faults_become_no_command(bad):
    r = simulate("straight", Scripted("faulty", lambda t: 0.0 if t < 1.0 else bad), seed=0)
    assert (r.safe_state[r.t > 1.1] > 0).all()
    assert np.all(np.isfinite(r.steer_cmd))


class Capped(Scripted):
    """Straight ahead, asking for a speed cap ``cap(t)`` and recording the measured steering angle."""

    def __init__(self, cap):
        super().__init__("capped", lambda t: 0.0)
        self.cap, self.angles = cap, []

    def command(self, obs):
        self.angles.append(obs.steer_angle)
        return SteeringCommand(0.0, source=self.name, speed=self.cap(obs.t))


def test_a_trackers_speed_cap_is_followed_and_a_bad_one_ignored():
    free = simulate("straight", Scripted("free", lambda t: 0.0), seed=0)
    capped = Capped(lambda t: 5.0 if t >= 5.0 else None)
    r = simulate("straight", capped, seed=0)
    assert np.allclose(r.v[r.t < 5.0], free.v[free.t < 5.0])  # no cap: the road's profile
    late = r.t > 10.0
    assert np.all(r.v[late] < 5.05) and free.v[free.t > 10.0].min() > 8.0  # braked to the cap and kept it
    assert np.all(np.diff(r.v) / r.dt >= -2.5 - 1e-6)  # at most the controller's braking
    assert all(a is not None and math.isfinite(a) for a in capped.angles)  # the steering-angle sensor
    bad = simulate("straight", Capped(lambda t: math.nan if t >= 5.0 else -1.0), seed=0)
    assert len(bad.v) == len(free.v) and np.allclose(bad.v, free.v)  # a cap that is no speed is ignored


@pytest.mark.parametrize("cap", [math.nan, math.inf, -1.0])
def test_a_cap_that_is_no_speed_is_dropped_with_its_reason(cap):
    cmd = safe_command(Capped(lambda t: cap), Observation(t=0.0, speed=5.0))
    assert cmd.steer == 0.0 and cmd.speed is None and "ignored" in cmd.reason


def test_leaving_the_corridor_ends_the_run_where_it_happened():
    r = simulate("straight", Scripted("drifter", lambda t: 0.02), seed=0)
    assert not r.success
    assert "centre line" in r.failure_reason
    assert r.failed_at_m == pytest.approx(r.s[-1], abs=0.5)
    # the rear axle was still within the lane; a front corner crossed +1.75 m
    assert 0.5 < r.lateral[-1] < 1.75


def test_shadow_mode_records_every_shadow_command():
    r = simulate("slight_curve", "reference", seed=1, shadows=["reference"])
    sh = r.shadows["reference"]
    assert len(sh.t) == len(r.control_t)
    assert np.allclose(sh.steer, sh.reference, atol=1e-12)  # the same driver in shadow commands the same


def test_kinematic_model_option_runs():
    from hybridtrack.sim import SimConfig

    r = simulate("steep_curve", "reference", seed=0, config=SimConfig(vehicle_model="kinematic"))
    assert r.success
    assert math.isfinite(r.lateral.max())


def test_scenario_objects_and_names_are_both_accepted():
    sc = load_scenario("straight")
    assert simulate(sc, "reference").scenario is sc


def test_damaged_nmea_is_counted_skipped_and_makes_gps_unreliable_until_a_good_fix():
    from hybridtrack.sensors.gnss import GnssConfig
    from hybridtrack.sim import SimConfig

    cfg = SimConfig(gnss=GnssConfig(corrupt=0.15))
    r = simulate("straight", "reference", seed=2, config=cfg)
    assert r.success and r.nmea_rejected > 10
    # after a damaged sentence no fix is held (quality -1) until the next good GGA
    assert (r.gnss_quality[r.t > 1.0] == -1).any() and (r.gnss_quality[r.t > 1.0] == 4).any()
    h = simulate("straight", "hybrid", seed=2, config=cfg)
    assert h.success, h.failure_reason

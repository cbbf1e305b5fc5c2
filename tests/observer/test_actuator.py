"""The actuator monitor: a derated steering found from the measured angle, and the speed cap it
calls for ahead of the route's steering swings (none on a straight, none without a derating)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from hybridtrack.maps.scenario import load_scenario
from hybridtrack.observer.actuator import ActuatorMonitor
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR
from hybridtrack.vehicle.actuator import SteeringActuator

DT = 0.01  # [s] the actuator's tick
CYCLE = 5  # ticks a control cycle (20 Hz)


def _drive(monitor: ActuatorMonitor, factor: float, command, seconds: float, car=CAR, cycle: int = CYCLE,
           extra: float = 0.0):
    """The simulator's actuator at ``factor`` of its rate limit and ``extra`` seconds of dead time
    beyond the car's, commanded ``command(t)`` every ``cycle`` ticks, the monitor fed as the
    observer feeds it (angle now, last cycle's command); a second drive with the same monitor goes on
    in time from the end of the first, its wheels at 0 again."""
    act = SteeringActuator(car, DT, extra)
    act.degrade(extra, factor)
    delta, sent, sent_at = 0.0, 0.0, None
    monitor.ever_derated = monitor.ever_delayed = False
    start = getattr(monitor, "clock", 0.0)
    for k in range(int(seconds / DT)):
        t = start + k * DT
        monitor.clock = t + DT
        if k % cycle == 0:
            monitor.update(t, delta, sent, sent_at)
            monitor.ever_derated |= monitor.derated
            monitor.ever_delayed |= monitor.delayed
            sent, sent_at = command(t), t
        act.push(sent)
        delta += act.rate(delta) * DT
    return delta


def _swing(monitor: ActuatorMonitor, factor: float, target: float = math.radians(20.0), seconds: float = 2.0):
    """A swing from 0 to ``target`` at t = 0.5 s."""
    return _drive(monitor, factor, lambda t: target if t >= 0.5 else 0.0, seconds)


@pytest.fixture(scope="module")
def roundabout():
    return load_scenario("roundabout").hdmap


@pytest.mark.parametrize("factor", [0.3, 0.5])
def test_a_derated_steering_is_found_in_a_swing_and_its_rate_estimated(roundabout, factor):
    monitor = ActuatorMonitor(CAR, roundabout)
    _swing(monitor, factor)
    assert monitor.derated
    assert monitor.rate == pytest.approx(factor * CAR.max_steer_rate, rel=0.02)


def test_the_nominal_steering_and_small_steps_are_not_a_derating(roundabout):
    monitor = ActuatorMonitor(CAR, roundabout)
    _swing(monitor, 1.0)  # a 20 deg swing at the full rate
    assert not monitor.derated and monitor.rate == CAR.max_steer_rate
    slow = ActuatorMonitor(CAR, roundabout)
    _swing(slow, 0.3, target=math.radians(2.0))  # a 2 deg step never reaches even the derated limit
    assert not slow.derated


@pytest.mark.parametrize(("hz", "dead_time"), [(20.0, 0.05), (10.0, 0.05), (50.0, 0.05), (20.0, 0.03), (20.0, 0.08)])
def test_a_healthy_steering_is_never_derated_whatever_the_rate_dead_time_and_commands(roundabout, hz, dead_time):
    # random steps, many of them beyond the steering limit: the monitor only reads cycles where one
    # command was in force throughout and the nominal actuator stayed at its limit
    car = replace(CAR, steer_dead_time=dead_time)
    rng = np.random.default_rng(3)
    steps = rng.uniform(-1.0, 1.0, 400)
    monitor = ActuatorMonitor(car, roundabout)
    _drive(monitor, 1.0, lambda t: float(steps[int(t / 0.3) % len(steps)]), 60.0, car, round(1.0 / (hz * DT)))
    assert not monitor.ever_derated and not monitor.ever_delayed


def test_the_nominal_rate_seen_again_ends_the_derating(roundabout):
    monitor = ActuatorMonitor(CAR, roundabout)
    _swing(monitor, 0.3)
    assert monitor.derated
    _swing(monitor, 1.0, target=math.radians(-20.0))
    assert not monitor.derated


def test_without_a_measured_angle_nothing_is_learned(roundabout):
    monitor = ActuatorMonitor(CAR, roundabout)
    for k in range(40):
        monitor.update(0.05 * k, None, 0.3, 0.05 * (k - 1) if k else None)
    assert not monitor.derated and monitor.cap(10.0, 5.0) is None


def test_the_cap_slows_the_car_ahead_of_a_swing_and_not_on_a_straight(roundabout):
    monitor = ActuatorMonitor(CAR, roundabout)
    _swing(monitor, 0.3)
    need = monitor.need
    swing = int(need.argmax())  # the steepest change of the kinematic steering on the route
    s_swing = swing * 0.1
    at = monitor.cap(s_swing, 4.2)
    assert at == pytest.approx(max(monitor.rate / need[swing], monitor.p.floor), rel=0.05)
    before = monitor.cap(s_swing - 5.0, 4.2)
    assert at < before < math.sqrt(at * at + 2.0 * monitor.p.brake * 5.0) + 1e-9  # braking toward it
    for station, speed in [(math.nan, 4.2), (s_swing, math.nan), (s_swing, math.inf), (1e9, 1e300), (-5.0, -1.0)]:
        cap = monitor.cap(station, speed)  # nonsense in: no cap, or a finite one
        assert cap is None or (math.isfinite(cap) and cap >= monitor.p.floor)
    straight = ActuatorMonitor(CAR, load_scenario("straight").hdmap)
    _swing(straight, 0.3)
    assert straight.derated and straight.cap(100.0, 11.0) is None  # no turning needed: no cap


def _weave(t: float) -> float:
    """A tracker's small weave at highway speed: 1 deg at 0.4 Hz."""
    return math.radians(1.0) * math.sin(2.0 * math.pi * 0.4 * t)


@pytest.mark.parametrize("extra", [0.05, 0.1, 0.2, 0.3])
def test_a_longer_dead_time_is_found_from_the_measured_angle_and_caps_the_speed(roundabout, extra):
    early = ActuatorMonitor(CAR, roundabout)
    _drive(early, 1.0, _weave, 0.5, extra=extra)  # found within 0.5 s of the weave's start
    assert early.delayed and early.extra == pytest.approx(extra)
    monitor = ActuatorMonitor(CAR, roundabout)
    _drive(monitor, 1.0, _weave, 3.0, extra=extra)
    assert monitor.extra == pytest.approx(extra)
    assert not monitor.derated  # the wheels start late, they do not turn slower
    cap = monitor.p.reach / (CAR.steer_dead_time + extra + CAR.steer_lag)
    assert monitor.cap(None, 27.0) == pytest.approx(cap)  # on any road, straight or not
    _drive(monitor, 1.0, _weave, 3.0)  # the steering recovered: the nominal dead time explains the angle again
    assert not monitor.delayed and monitor.cap(None, 27.0) is None


def test_a_steady_command_tells_no_dead_time_from_another(roundabout):
    monitor = ActuatorMonitor(CAR, roundabout)
    _drive(monitor, 1.0, lambda t: math.radians(2.0), 10.0, extra=0.3)
    assert not monitor.ever_delayed


def test_the_motion_over_a_longer_dead_time_follows_the_commands_already_sent(roundabout):
    monitor = ActuatorMonitor(CAR, roundabout)
    assert monitor.motion(20.0, 0.0) == (0.0, 0.0, 0.0)  # nothing measured yet
    extra, v = 0.2, 20.0
    _drive(monitor, 1.0, _weave, 3.0, extra=extra)
    assert monitor.delayed
    held = ActuatorMonitor(CAR, roundabout)  # the same dead time, then a command held long enough to settle
    _drive(held, 1.0, lambda t: _weave(t) if t < 3.0 else math.radians(1.5), 6.0, extra=extra)
    assert held.extra == pytest.approx(extra)
    gain = v / (CAR.wheelbase + CAR.understeer_gradient * v * v)
    dx, dy, dyaw = held.motion(v, gain * math.radians(1.5))  # the yaw rate the model expects: no residual
    assert dyaw == pytest.approx(gain * math.radians(1.5) * extra, rel=1e-3)  # the arc of the wheel angle held
    assert dx == pytest.approx(v * extra, rel=1e-3) and dy == pytest.approx(0.5 * v * extra * dyaw, rel=1e-2)
    for speed in (math.nan, math.inf, -5.0):
        assert all(math.isfinite(c) for c in held.motion(speed, math.nan))

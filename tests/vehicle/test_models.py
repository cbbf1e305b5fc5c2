import math

import numpy as np
import pytest

from hybridtrack.vehicle import IONIQ_ELECTRIC_2020, SteeringActuator, VehicleParams, make_model
from hybridtrack.vehicle.models import Idx

P = IONIQ_ELECTRIC_2020


def _commonroad_params(p: VehicleParams):
    """CommonRoad's parameter object with our geometry, mass and an equal front/rear stiffness."""
    vm = pytest.importorskip("vehiclemodels.parameters_vehicle2")
    cr = vm.parameters_vehicle2()
    cr.a, cr.b = p.cg_to_front, p.cg_to_rear
    cr.m, cr.I_z, cr.h_s = p.mass, p.yaw_inertia, p.cg_height
    cr.tire.p_dy1 = p.friction
    cr.tire.p_ky1 = -p.cornering_rear * p.friction  # C_S = -p_ky1 / p_dy1
    cr.steering.min, cr.steering.max = -p.max_steer, p.max_steer
    cr.steering.v_min, cr.steering.v_max = -p.max_steer_rate, p.max_steer_rate
    cr.longitudinal.a_max, cr.longitudinal.v_max, cr.longitudinal.v_min = p.max_accel, p.max_speed, 0.0
    cr.longitudinal.v_switch = 1e3
    return cr


def test_dynamic_model_matches_commonroad_st_with_equal_stiffness():
    from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st

    ours = VehicleParams(cornering_front=20.0, cornering_rear=20.0)
    cr = _commonroad_params(ours)
    model = make_model("dynamic", ours)
    rng = np.random.default_rng(1)
    for _ in range(200):
        x = [rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-0.5, 0.5), rng.uniform(0.5, 30),
             rng.uniform(-3, 3), rng.uniform(-0.5, 0.5), rng.uniform(-0.1, 0.1)]
        u = [rng.uniform(-0.4, 0.4), rng.uniform(-2.5, 2.5)]
        assert model.rhs(x, *u) == pytest.approx(vehicle_dynamics_st(x, u, cr), rel=1e-10, abs=1e-12)


def test_kinematic_model_matches_commonroad_ks_cog():
    from vehiclemodels.utils.vehicle_dynamics_ks_cog import vehicle_dynamics_ks_cog

    cr = _commonroad_params(P)
    model = make_model("kinematic", P)
    rng = np.random.default_rng(2)
    for _ in range(100):
        x = [rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-0.5, 0.5), rng.uniform(0, 30),
             rng.uniform(-3, 3), 0.0, 0.0]
        u = [rng.uniform(-0.4, 0.4), rng.uniform(-2.5, 2.5)]
        assert model.rhs(x, *u)[:5] == pytest.approx(vehicle_dynamics_ks_cog(x[:5], u, cr), rel=1e-10, abs=1e-12)


def _rear_axle_radius(kind: str, v: float, delta: float, seconds: float = 40.0) -> float:
    model = make_model(kind, P)
    x = model.initial(0.0, 0.0, 0.0, v, delta)
    pts = []
    for i in range(int(seconds / 0.01)):
        x = model.step(x, 0.0, 0.0, 0.01)
        if i > seconds / 0.02:  # second half: steady state
            st = model.state(x, 0.0)
            pts.append((st.x, st.y))
    pts = np.array(pts)
    # algebraic circle fit: x^2 + y^2 + D x + E y + F = 0
    a = np.column_stack([pts[:, 0], pts[:, 1], np.ones(len(pts))])
    b = -(pts[:, 0] ** 2 + pts[:, 1] ** 2)
    d, e, f = np.linalg.lstsq(a, b, rcond=None)[0]
    return math.sqrt(d * d / 4 + e * e / 4 - f)


@pytest.mark.parametrize("kind", ["kinematic", "dynamic"])
def test_steady_cornering_radius_is_wheelbase_over_tan_delta_at_low_speed(kind):
    delta = 0.1
    radius = _rear_axle_radius(kind, 2.0, delta)
    assert radius == pytest.approx(P.wheelbase / math.tan(delta), rel=0.01)


def test_understeer_grows_with_speed_in_the_dynamic_model():
    delta = 0.03
    radii = [_rear_axle_radius("dynamic", v, delta, 20.0) for v in (5.0, 12.0, 20.0, 28.0)]
    assert all(b > a for a, b in zip(radii, radii[1:], strict=False))
    # and by the linear single-track formula R = (L + K v^2) / delta
    assert radii[-1] == pytest.approx((P.wheelbase + P.understeer_gradient * 28.0**2) / delta, rel=0.03)
    assert _rear_axle_radius("kinematic", 28.0, delta, 20.0) == pytest.approx(P.wheelbase / math.tan(delta), rel=0.01)


def test_model_stays_finite_down_to_standstill():
    model = make_model("dynamic", P)
    x = model.initial(0.0, 0.0, 0.0, 5.0, 0.2)
    for _ in range(600):
        x = model.step(x, 0.0, -2.0, 0.01)
    assert all(math.isfinite(v) for v in x)
    assert x[Idx.v] == 0.0


def test_steering_actuator_dead_time_lag_and_rate_limit():
    act = SteeringActuator(P, 0.01)
    model = make_model("kinematic", P)
    x = model.initial(0.0, 0.0, 0.0, 5.0)
    deltas = []
    for _ in range(300):
        act.push(0.3)
        x = model.step(x, act.rate(x[Idx.steer]), 0.0, 0.01)
        deltas.append(x[Idx.steer])
    deltas = np.array(deltas)
    delay_ticks = round(P.steer_dead_time / 0.01)
    assert np.all(deltas[: delay_ticks] == 0.0)  # dead time
    assert np.max(np.diff(deltas)) <= P.max_steer_rate * 0.01 + 1e-12  # rate limit
    assert deltas[-1] == pytest.approx(0.3, abs=1e-3)  # lag converges
    assert act.rate(0.0) > 0
    with pytest.raises(ValueError, match="finite"):
        act.push(float("nan"))


def test_angle_limit_holds_for_any_command():
    act = SteeringActuator(P, 0.01)
    model = make_model("dynamic", P)
    x = model.initial(0.0, 0.0, 0.0, 3.0)
    for _ in range(500):
        act.push(5.0)
        x = model.step(x, act.rate(x[Idx.steer]), 0.0, 0.01)
        assert abs(x[Idx.steer]) <= P.max_steer + 1e-12


def test_params_are_validated_and_sensor_positions_follow_the_mount():
    with pytest.raises(ValueError, match="wheelbase"):
        VehicleParams(wheelbase=-1.0)
    assert P.front_bumper_x == pytest.approx(3.60)
    assert P.camera_x == pytest.approx(3.60 - 2.13)
    assert P.gnss_x == pytest.approx(3.60 - 0.825)
    assert P.rear_bumper_x == pytest.approx(3.60 - 4.47)
    assert P.max_steer * P.steering_ratio == pytest.approx(math.radians(525), rel=0.01)


@pytest.mark.parametrize("kind", ["kinematic", "dynamic"])
def test_the_compiled_rk4_step_is_the_rk4_of_the_model_equations_to_the_last_bit(kind):
    """The step runs compiled; it must equal RK4 written out in Python on the same equations."""
    from hybridtrack.units import wrap_angle

    model = make_model(kind, P)
    rng = np.random.default_rng(3)
    for _ in range(300):
        x = [rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-0.6, 0.6), rng.choice([0.05, 3.0, 25.0]),
             rng.uniform(-3.2, 3.2), rng.uniform(-0.5, 0.5), rng.uniform(-0.1, 0.1)]
        us, ua, dt, a_lat = rng.uniform(-0.6, 0.6), rng.uniform(-3.5, 3.5), 0.01, rng.uniform(-1, 1)
        n = 1
        if kind == "dynamic" and x[3] >= 0.1:
            lam = 9.81 * P.friction * (P.cornering_front * P.cg_to_rear + P.cornering_rear * P.cg_to_front)
            n = max(1, math.ceil(dt * lam / (P.wheelbase * x[3]) / 2.0))
        h, y = dt / n, list(x)
        for _ in range(n):
            k1 = model.rhs(y, us, ua, a_lat)
            k2 = model.rhs([a + 0.5 * h * b for a, b in zip(y, k1, strict=True)], us, ua, a_lat)
            k3 = model.rhs([a + 0.5 * h * b for a, b in zip(y, k2, strict=True)], us, ua, a_lat)
            k4 = model.rhs([a + h * b for a, b in zip(y, k3, strict=True)], us, ua, a_lat)
            y = [a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4, strict=True)]
        y[2] = min(max(y[2], -P.max_steer), P.max_steer)
        y[3] = max(y[3], 0.0)
        if kind == "kinematic" or y[3] < 0.1:
            y[6] = math.atan(math.tan(y[2]) * P.cg_to_rear / P.wheelbase)
            y[5] = y[3] * math.cos(y[6]) * math.tan(y[2]) / P.wheelbase
        y[4] = wrap_angle(y[4])
        assert model.step(x, us, ua, dt, a_lat) == y

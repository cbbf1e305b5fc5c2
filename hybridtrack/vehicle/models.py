"""Vehicle models: CommonRoad's kinematic and dynamic single-track models with our parameters.

The equations are those of CommonRoad's vehicle models (Althoff and Wuersching, "CommonRoad:
Vehicle Models", 2020a: ``vehicle_dynamics_ks_cog`` and ``vehicle_dynamics_st``), written in
plain floats for speed, with one change: the front and rear cornering stiffness are separate
parameters (CommonRoad 3.0.2 derives both from one tyre coefficient, which makes the car neutral
steer). With equal stiffness they agree with ``vehiclemodels`` to machine precision; the test
``tests/vehicle/test_models.py`` checks that against the installed package.

State (CommonRoad order, reference point: centre of gravity)::

    0 x_cg [m]  1 y_cg [m]  2 delta [rad]  3 v [m/s]  4 psi [rad]  5 psi_dot [rad/s]  6 beta [rad]

Input: steering velocity [rad/s] and longitudinal acceleration [m/s^2].
Integration: fixed-step RK4; the dynamic model sub-steps at low speed where its lateral
dynamics get stiff, and becomes kinematic below 0.1 m/s as CommonRoad's does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridtrack.jit import jit
from hybridtrack.units import G
from hybridtrack.vehicle.params import VehicleParams
from hybridtrack.vehicle.state import VehicleState


class Idx:
    """Names of the state slots."""

    x = 0
    y = 1
    steer = 2
    v = 3
    yaw = 4
    yaw_rate = 5
    slip = 6


KINEMATIC_BELOW = 0.1  # [m/s] CommonRoad's switch to the kinematic model


def model_params(p: VehicleParams) -> tuple[float, ...]:
    """The parameters the model equations read, as one tuple of floats (for the compiled step)."""
    return (p.wheelbase, p.cg_to_rear, p.cg_to_front, p.friction, p.cornering_front, p.cornering_rear, p.cg_height,
            p.mass, p.yaw_inertia, p.max_steer, p.max_steer_rate, p.max_accel, p.max_speed)


@jit
def _constrain(x, u_steer, u_acc, p):
    """CommonRoad's steering and acceleration constraints (limits of angle, rate, accel, speed)."""
    max_steer, max_rate, max_acc, max_speed = p[9], p[10], p[11], p[12]
    d = x[2]
    if (d <= -max_steer and u_steer <= 0) or (d >= max_steer and u_steer >= 0):
        u_steer = 0.0
    else:
        u_steer = min(max(u_steer, -max_rate), max_rate)
    v = x[3]
    if (v <= 0.0 and u_acc <= 0) or (v >= max_speed and u_acc >= 0):  # noqa: SIM108 - as CommonRoad writes it
        u_acc = 0.0
    else:
        u_acc = min(max(u_acc, -max_acc), max_acc)
    return u_steer, u_acc


@jit
def _kinematic_rhs(x, us, ua, p):
    """CommonRoad's kinematic single track about the centre of gravity (+ its beta, yaw-rate rates)."""
    lwb, lr = p[0], p[1]
    d, v, psi, slip = x[2], x[3], x[4], x[6]
    beta = math.atan(math.tan(d) * lr / lwb)
    cos_d = math.cos(d)
    tan_d = math.tan(d)
    d_beta = (lr * us) / (lwb * cos_d**2 * (1 + (tan_d**2 * lr / lwb) ** 2))
    dd_psi = (
        ua * math.cos(slip) * tan_d - v * math.sin(slip) * d_beta * tan_d + v * math.cos(slip) * us / cos_d**2
    ) / lwb
    return (v * math.cos(beta + psi), v * math.sin(beta + psi), us, ua, v * math.cos(beta) * tan_d / lwb, dd_psi,
            d_beta)


@jit
def _dynamic_rhs(x, us, ua, p, a_lat):
    """CommonRoad's single-track model with linear tyres (``vehicle_dynamics_st``).

    ``a_lat`` [m/s^2] is an external lateral acceleration on the body (g sin(bank) on a banked
    road, + to the left); it enters the slip-angle equation as a_lat / v.
    """
    v = x[3]
    if abs(v) < KINEMATIC_BELOW:
        return _kinematic_rhs(x, us, ua, p)
    lr, lf, mu, csf, csr, h, m, inertia = p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    d, psi, r, beta = x[2], x[4], x[5], x[6]
    fz_f = G * lr - ua * h
    fz_r = G * lf + ua * h
    k = mu * m / (inertia * (lr + lf))
    dd_psi = (
        -k / v * (lf**2 * csf * fz_f + lr**2 * csr * fz_r) * r
        + k * (lr * csr * fz_r - lf * csf * fz_f) * beta
        + k * lf * csf * fz_f * d
    )
    kb = mu / (lr + lf)
    d_beta = (
        (kb / v**2 * (csr * fz_r * lr - csf * fz_f * lf) - 1) * r
        - kb / v * (csr * fz_r + csf * fz_f) * beta
        + kb / v * (csf * fz_f) * d
        + a_lat / v
    )
    return (v * math.cos(beta + psi), v * math.sin(beta + psi), us, ua, r, dd_psi, d_beta)


@jit
def lateral_step(beta, yaw_rate, delta, v, a_lat, dt, n, p):
    """(body slip, yaw rate) of the dynamic single track after ``dt`` [s] at a road-wheel angle
    ``delta`` and speed ``v`` held, in ``n`` explicit Euler steps, with no longitudinal
    acceleration (no load transfer): an observer's model of the car (trackers/heading.YawModel)."""
    h = dt / n
    for _ in range(n):
        d = _dynamic_rhs((0.0, 0.0, delta, v, 0.0, yaw_rate, beta), 0.0, 0.0, p, a_lat)
        yaw_rate, beta = yaw_rate + h * d[5], beta + h * d[6]
    return beta, yaw_rate


@jit
def _derivative(x, u_steer, u_acc, a_lat, dynamic, p):
    us, ua = _constrain(x, u_steer, u_acc, p)
    return _dynamic_rhs(x, us, ua, p, a_lat) if dynamic else _kinematic_rhs(x, us, ua, p)


@jit
def _wrap(a):
    """``units.wrap_angle`` for one float, written out for the compiled step."""
    if -math.pi < a <= math.pi:
        return a
    w = np.fmod(a + math.pi, 2.0 * math.pi)
    w = w + 2.0 * math.pi if w < 0 else w
    w -= math.pi
    return math.pi if w <= -math.pi else w


@jit
def _rk4(x, u_steer, u_acc, dt, a_lat, dynamic, p):
    """One RK4 step of length dt with the input held (sub-stepped where the dynamic model is stiff),
    then the angle and speed limits, the kinematic slip and yaw rate, and the yaw wrapped."""
    lwb, lr, lf, mu, csf, csr = p[0], p[1], p[2], p[3], p[4], p[5]
    n = 1
    if dynamic and x[3] >= KINEMATIC_BELOW:
        # fastest lateral eigenvalue ~ g mu (C_Sf lr + C_Sr lf) / (L v); keep dt * lambda < 2 for RK4
        lam = G * mu * (csf * lr + csr * lf)
        lam /= lwb * x[3]
        n = max(1, math.ceil(dt * lam / 2.0))
    h = dt / n
    half = 0.5 * h
    sixth = h / 6.0
    for _ in range(n):
        k1 = _derivative(x, u_steer, u_acc, a_lat, dynamic, p)
        x2 = (x[0] + half * k1[0], x[1] + half * k1[1], x[2] + half * k1[2], x[3] + half * k1[3],
              x[4] + half * k1[4], x[5] + half * k1[5], x[6] + half * k1[6])
        k2 = _derivative(x2, u_steer, u_acc, a_lat, dynamic, p)
        x3 = (x[0] + half * k2[0], x[1] + half * k2[1], x[2] + half * k2[2], x[3] + half * k2[3],
              x[4] + half * k2[4], x[5] + half * k2[5], x[6] + half * k2[6])
        k3 = _derivative(x3, u_steer, u_acc, a_lat, dynamic, p)
        x4 = (x[0] + h * k3[0], x[1] + h * k3[1], x[2] + h * k3[2], x[3] + h * k3[3],
              x[4] + h * k3[4], x[5] + h * k3[5], x[6] + h * k3[6])
        k4 = _derivative(x4, u_steer, u_acc, a_lat, dynamic, p)
        x = (x[0] + sixth * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
             x[1] + sixth * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
             x[2] + sixth * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]),
             x[3] + sixth * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3]),
             x[4] + sixth * (k1[4] + 2 * k2[4] + 2 * k3[4] + k4[4]),
             x[5] + sixth * (k1[5] + 2 * k2[5] + 2 * k3[5] + k4[5]),
             x[6] + sixth * (k1[6] + 2 * k2[6] + 2 * k3[6] + k4[6]))
    max_steer = p[9]
    steer = min(max(x[2], -max_steer), max_steer)
    v = max(x[3], 0.0)
    yaw_rate, slip = x[5], x[6]
    if not dynamic or v < KINEMATIC_BELOW:
        # kinematic: slip and yaw rate are algebraic in the steering angle
        slip = math.atan(math.tan(steer) * lr / lwb)
        yaw_rate = v * math.cos(slip) * math.tan(steer) / lwb
    return (x[0], x[1], steer, v, _wrap(x[4]), yaw_rate, slip)


@dataclass
class VehicleModel:
    """A single-track model integrated with RK4; ``kind`` is 'kinematic' or 'dynamic'."""

    params: VehicleParams
    kind: str = "dynamic"

    def __post_init__(self):
        if self.kind not in ("kinematic", "dynamic"):
            raise ValueError(f"vehicle model kind must be 'kinematic' or 'dynamic', got {self.kind!r}")
        self._dynamic = self.kind == "dynamic"
        self._p = model_params(self.params)

    def rhs(self, x: list[float], u_steer: float, u_acc: float, a_lat: float = 0.0) -> list[float]:
        return list(_derivative(tuple(map(float, x)), float(u_steer), float(u_acc), float(a_lat), self._dynamic,
                                self._p))

    def step(self, x: list[float], u_steer: float, u_acc: float, dt: float, a_lat: float = 0.0) -> list[float]:
        """One RK4 step of length dt [s] with the input held; returns the new state."""
        return list(_rk4(tuple(map(float, x)), float(u_steer), float(u_acc), float(dt), float(a_lat), self._dynamic,
                         self._p))

    # --- conversions between the CoG state vector and the rear-axle VehicleState ---
    def initial(self, x_rear: float, y_rear: float, yaw: float, v: float, steer: float = 0.0) -> list[float]:
        p = self.params
        lr = p.cg_to_rear
        slip = math.atan(math.tan(steer) * lr / p.wheelbase)
        r = v * math.cos(slip) * math.tan(steer) / p.wheelbase
        return [x_rear + lr * math.cos(yaw), y_rear + lr * math.sin(yaw), steer, v, yaw, r, slip]

    def state(self, x: list[float], t: float, accel: float = 0.0) -> VehicleState:
        lr = self.params.cg_to_rear
        yaw = x[Idx.yaw]
        return VehicleState(
            t=t,
            x=x[Idx.x] - lr * math.cos(yaw),
            y=x[Idx.y] - lr * math.sin(yaw),
            yaw=yaw,
            v=x[Idx.v],
            steer=x[Idx.steer],
            yaw_rate=x[Idx.yaw_rate],
            slip=x[Idx.slip],
            accel=accel,
        )


def KinematicBicycle(params: VehicleParams) -> VehicleModel:  # noqa: N802 - a named constructor
    """CommonRoad's kinematic single-track model with the given parameters."""
    return VehicleModel(params, "kinematic")


def DynamicSingleTrack(params: VehicleParams) -> VehicleModel:  # noqa: N802
    """CommonRoad's dynamic single-track model (linear tyres, load transfer) with the given parameters."""
    return VehicleModel(params, "dynamic")


def make_model(kind: str, params: VehicleParams) -> VehicleModel:
    return VehicleModel(params, kind)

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

from hybridtrack.units import G, wrap_angle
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


def _constrain(x: list[float], u_steer: float, u_acc: float, p: VehicleParams) -> tuple[float, float]:
    """CommonRoad's steering and acceleration constraints (limits of angle, rate, accel, speed)."""
    d = x[Idx.steer]
    if (d <= -p.max_steer and u_steer <= 0) or (d >= p.max_steer and u_steer >= 0):
        u_steer = 0.0
    else:
        u_steer = min(max(u_steer, -p.max_steer_rate), p.max_steer_rate)
    v = x[Idx.v]
    if (v <= 0.0 and u_acc <= 0) or (v >= p.max_speed and u_acc >= 0):
        u_acc = 0.0
    else:
        u_acc = min(max(u_acc, -p.max_accel), p.max_accel)
    return u_steer, u_acc


def _kinematic_rhs(x, us, ua, p: VehicleParams, a_lat: float = 0.0) -> list[float]:
    """CommonRoad's kinematic single track about the centre of gravity (+ its beta, yaw-rate rates)."""
    lwb, lr = p.wheelbase, p.cg_to_rear
    d, v, psi, slip = x[2], x[3], x[4], x[6]
    beta = math.atan(math.tan(d) * lr / lwb)
    cos_d = math.cos(d)
    tan_d = math.tan(d)
    d_beta = (lr * us) / (lwb * cos_d**2 * (1 + (tan_d**2 * lr / lwb) ** 2))
    dd_psi = (
        ua * math.cos(slip) * tan_d - v * math.sin(slip) * d_beta * tan_d + v * math.cos(slip) * us / cos_d**2
    ) / lwb
    return [
        v * math.cos(beta + psi),
        v * math.sin(beta + psi),
        us,
        ua,
        v * math.cos(beta) * tan_d / lwb,
        dd_psi,
        d_beta,
    ]


def _dynamic_rhs(x, us, ua, p: VehicleParams, a_lat: float = 0.0) -> list[float]:
    """CommonRoad's single-track model with linear tyres (``vehicle_dynamics_st``).

    ``a_lat`` [m/s^2] is an external lateral acceleration on the body (g sin(bank) on a banked
    road, + to the left); it enters the slip-angle equation as a_lat / v.
    """
    v = x[3]
    if abs(v) < KINEMATIC_BELOW:
        return _kinematic_rhs(x, us, ua, p)
    mu, csf, csr = p.friction, p.cornering_front, p.cornering_rear
    lf, lr, h, m, inertia = p.cg_to_front, p.cg_to_rear, p.cg_height, p.mass, p.yaw_inertia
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
    return [v * math.cos(beta + psi), v * math.sin(beta + psi), us, ua, r, dd_psi, d_beta]


@dataclass
class VehicleModel:
    """A single-track model integrated with RK4; ``kind`` is 'kinematic' or 'dynamic'."""

    params: VehicleParams
    kind: str = "dynamic"

    def __post_init__(self):
        if self.kind not in ("kinematic", "dynamic"):
            raise ValueError(f"vehicle model kind must be 'kinematic' or 'dynamic', got {self.kind!r}")
        self._rhs = _dynamic_rhs if self.kind == "dynamic" else _kinematic_rhs

    def rhs(self, x: list[float], u_steer: float, u_acc: float, a_lat: float = 0.0) -> list[float]:
        us, ua = _constrain(x, u_steer, u_acc, self.params)
        return self._rhs(x, us, ua, self.params, a_lat)

    def _substeps(self, v: float, dt: float) -> int:
        if self.kind == "kinematic" or v < KINEMATIC_BELOW:
            return 1
        p = self.params
        # fastest lateral eigenvalue ~ g mu (C_Sf lr + C_Sr lf) / (L v); keep dt * lambda < 2 for RK4
        lam = G * p.friction * (p.cornering_front * p.cg_to_rear + p.cornering_rear * p.cg_to_front)
        lam /= p.wheelbase * v
        return max(1, math.ceil(dt * lam / 2.0))

    def step(self, x: list[float], u_steer: float, u_acc: float, dt: float, a_lat: float = 0.0) -> list[float]:
        """One RK4 step of length dt [s] with the input held; returns the new state."""
        n = self._substeps(x[Idx.v], dt)
        h = dt / n
        for _ in range(n):
            k1 = self.rhs(x, u_steer, u_acc, a_lat)
            k2 = self.rhs([a + 0.5 * h * b for a, b in zip(x, k1, strict=True)], u_steer, u_acc, a_lat)
            k3 = self.rhs([a + 0.5 * h * b for a, b in zip(x, k2, strict=True)], u_steer, u_acc, a_lat)
            k4 = self.rhs([a + h * b for a, b in zip(x, k3, strict=True)], u_steer, u_acc, a_lat)
            x = [
                a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4)
                for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)
            ]
        p = self.params
        x[Idx.steer] = min(max(x[Idx.steer], -p.max_steer), p.max_steer)
        x[Idx.v] = max(x[Idx.v], 0.0)
        if self.kind == "kinematic" or x[Idx.v] < KINEMATIC_BELOW:
            # kinematic: slip and yaw rate are algebraic in the steering angle
            d = x[Idx.steer]
            x[Idx.slip] = math.atan(math.tan(d) * p.cg_to_rear / p.wheelbase)
            x[Idx.yaw_rate] = x[Idx.v] * math.cos(x[Idx.slip]) * math.tan(d) / p.wheelbase
        x[Idx.yaw] = wrap_angle(x[Idx.yaw])
        return x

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

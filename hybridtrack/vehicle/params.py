"""Vehicle parameters: Hyundai Ioniq Electric 2020 (SPEC section 2).

Geometry and steering come from the paper and the manufacturer; mass, inertia and tyre data
are documented estimates (no public measurement exists); each field says which.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hybridtrack.units import G


@dataclass(frozen=True)
class VehicleParams:
    # --- geometry (paper / Hyundai data sheet) ---
    wheelbase: float = 2.70  # [m], Hyundai Ioniq Electric 2020
    length: float = 4.47  # [m], Hyundai data sheet
    width: float = 1.82  # [m], Hyundai data sheet
    front_overhang: float = 0.90  # [m], bumper to front axle (SPEC section 2, "about 0.9 m")
    # --- steering (SPEC section 2, the authors' own scaling) ---
    steering_ratio: float = 14.7  # [-], 525 deg steering wheel <-> 35.75 deg road wheel
    max_steer: float = 0.624  # [rad], road-wheel angle limit (35.75 deg)
    max_steer_rate: float = 0.50  # [rad/s], road wheel; estimate for the EPS motor (~420 deg/s wheel)
    steer_lag: float = 0.08  # [s], first-order lag of the EPS position loop; estimate
    steer_dead_time: float = 0.05  # [s], CAN + EPS dead time; estimate
    # --- sensor mounts, from the front bumper / the ground (paper Fig. 3) ---
    camera_from_bumper: float = 2.13  # [m]
    camera_height: float = 1.55  # [m]
    gnss_from_bumper: float = 0.825  # [m]
    gnss_height: float = 0.93  # [m]
    imu_from_bumper: float = 3.78  # [m]
    imu_height: float = 0.80  # [m]
    # --- mass and inertia: estimates ---
    mass: float = 1650.0  # [kg], 1527 kg kerb (Hyundai) + driver and equipment; estimate
    cg_to_front: float = 1.13  # [m], lf; about 58 % of the weight on the front axle; estimate
    yaw_inertia: float = 2900.0  # [kg m^2], ~ m * lf * lr; estimate
    cg_height: float = 0.55  # [m], estimate
    # --- tyres (CommonRoad single-track form: cornering stiffness per unit axle load) ---
    friction: float = 1.0  # [-], dry asphalt
    cornering_front: float = 15.0  # [1/rad], C_Sf; estimate, softer than the rear -> understeer
    cornering_rear: float = 20.0  # [1/rad], C_Sr; estimate
    # --- longitudinal ---
    max_accel: float = 3.0  # [m/s^2], drive and brake limit in the models
    max_speed: float = 45.0  # [m/s]

    def __post_init__(self):
        for name in ("wheelbase", "length", "width", "mass", "yaw_inertia", "max_steer", "cg_to_front"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"vehicle parameter {name} must be finite and > 0, got {value}")
        if not self.cg_to_front < self.wheelbase:
            raise ValueError("vehicle parameter cg_to_front must be shorter than the wheelbase")

    # Positions in the vehicle frame: origin at the rear-axle centre, x forward, y left.
    @property
    def cg_to_rear(self) -> float:
        """lr [m], centre of gravity to rear axle."""
        return self.wheelbase - self.cg_to_front

    @property
    def front_bumper_x(self) -> float:
        """[m] x of the front bumper in the vehicle frame."""
        return self.wheelbase + self.front_overhang

    @property
    def rear_bumper_x(self) -> float:
        """[m] x of the rear bumper in the vehicle frame (negative)."""
        return self.front_bumper_x - self.length

    @property
    def camera_x(self) -> float:
        return self.front_bumper_x - self.camera_from_bumper

    @property
    def gnss_x(self) -> float:
        """[m] lever arm of the GNSS antenna along x (the antenna sits near the front axle)."""
        return self.front_bumper_x - self.gnss_from_bumper

    @property
    def imu_x(self) -> float:
        return self.front_bumper_x - self.imu_from_bumper

    @property
    def understeer_gradient(self) -> float:
        """K [rad/(m/s^2)]: steady-state delta = L / R + K * a_y (single-track, linear tyres)."""
        return (1.0 / self.cornering_front - 1.0 / self.cornering_rear) / (self.friction * G)

    @property
    def rear_slip_gain(self) -> float:
        """[rad / (m/s^2)] the rear axle's slip angle per lateral acceleration (linear tyres): its course
        is the yaw less this times a_y, so dead reckoning along the yaw alone would drift in curves."""
        return 1.0 / (self.friction * G * self.cornering_rear)

    def footprint(self) -> tuple[tuple[float, float], ...]:
        """The body's four corners in the vehicle frame: front-left, front-right, rear-right, rear-left."""
        half = self.width / 2.0
        f, r = self.front_bumper_x, self.rear_bumper_x
        return ((f, half), (f, -half), (r, -half), (r, half))


IONIQ_ELECTRIC_2020 = VehicleParams()

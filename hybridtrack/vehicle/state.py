"""The vehicle state with named fields (rear-axle pose in the UTM world frame)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class VehicleState:
    t: float  # [s]
    x: float  # [m] rear-axle centre, UTM east
    y: float  # [m] rear-axle centre, UTM north
    yaw: float  # [rad] CCW from east, wrapped
    v: float  # [m/s] speed of the centre of gravity
    steer: float  # [rad] road-wheel angle
    yaw_rate: float  # [rad/s]
    slip: float  # [rad] body slip angle at the centre of gravity
    accel: float = 0.0  # [m/s^2] longitudinal acceleration applied

    @property
    def lateral_accel(self) -> float:
        """[m/s^2] a_y ~ v * (yaw rate + slip rate); steady-state form v * yaw_rate."""
        return self.v * self.yaw_rate

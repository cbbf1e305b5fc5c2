"""Simulated IMU (WitMotion HWT901B class): yaw at 100 Hz with noise and a slow bias drift."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridtrack.units import wrap_angle


@dataclass(frozen=True)
class ImuConfig:
    rate_hz: float = 100.0  # [Hz]
    latency: float = 0.005  # [s]
    sigma_static: float = math.radians(0.05)  # [rad] data sheet, static
    sigma_dynamic: float = math.radians(0.1)  # [rad] data sheet, dynamic
    dynamic_above: float = math.radians(2.0)  # [rad/s] yaw rate above which "dynamic" applies
    bias_walk: float = math.radians(0.02)  # [rad/sqrt(s)] random walk of the yaw bias; estimate
    initial_bias: float = math.radians(0.1)  # [rad] sigma of the bias at start; estimate
    rate_sigma: float = math.radians(0.1)  # [rad/s] gyro noise


@dataclass(frozen=True)
class ImuSample:
    stamp: float  # [s] measurement time
    yaw: float  # [rad] wrapped
    yaw_rate: float  # [rad/s]


class SimulatedImu:
    def __init__(self, config: ImuConfig, rng: np.random.Generator):
        self.config = config
        self.rng = rng
        self.bias = float(rng.normal(0.0, config.initial_bias))

    def measure(self, t: float, yaw: float, yaw_rate: float) -> ImuSample:
        c = self.config
        self.bias += float(self.rng.normal(0.0, c.bias_walk * math.sqrt(1.0 / c.rate_hz)))
        sigma = c.sigma_dynamic if abs(yaw_rate) > c.dynamic_above else c.sigma_static
        yaw_m = wrap_angle(yaw + self.bias + self.rng.normal(0.0, sigma))
        rate_m = yaw_rate + float(self.rng.normal(0.0, c.rate_sigma))
        return ImuSample(stamp=t, yaw=yaw_m, yaw_rate=rate_m)

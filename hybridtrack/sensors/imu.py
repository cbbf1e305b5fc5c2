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

    def __post_init__(self):
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"IMU rate_hz must be finite and > 0, got {self.rate_hz}")
        for name in ("latency", "sigma_static", "sigma_dynamic", "dynamic_above", "bias_walk", "initial_bias",
                     "rate_sigma"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):  # the noise is drawn as sigma times a standard normal
                raise ValueError(f"IMU {name} must be finite and >= 0, got {value}")


@dataclass(frozen=True)
class ImuSample:
    stamp: float  # [s] measurement time
    yaw: float  # [rad] wrapped
    yaw_rate: float  # [rad/s]


class SimulatedImu:
    """Three normal draws a sample (bias walk, yaw noise, rate noise), from its own generator.

    The draws are taken from the generator in blocks: ``rng.normal(0, s)`` is ``s`` times the
    generator's next standard normal, so a block of standard normals scaled one by one gives the
    very numbers that three ``normal`` calls a sample would, in the same order."""

    BLOCK = 3 * 512  # standard normals drawn at a time (512 samples)

    def __init__(self, config: ImuConfig, rng: np.random.Generator):
        self.config = config
        self.rng = rng
        self.bias = float(rng.normal(0.0, config.initial_bias))
        self._walk = config.bias_walk * math.sqrt(1.0 / config.rate_hz)
        self._z: list[float] = []
        self._next = 0

    def measure(self, t: float, yaw: float, yaw_rate: float) -> ImuSample:
        c = self.config
        k = self._next
        if k + 3 > len(self._z):
            self._z, k = self.rng.standard_normal(self.BLOCK).tolist(), 0
        z = self._z
        self._next = k + 3
        self.bias += self._walk * z[k]
        sigma = c.sigma_dynamic if abs(yaw_rate) > c.dynamic_above else c.sigma_static
        yaw_m = wrap_angle(yaw + self.bias + sigma * z[k + 1])
        rate_m = yaw_rate + c.rate_sigma * z[k + 2]
        return ImuSample(stamp=t, yaw=yaw_m, yaw_rate=rate_m)

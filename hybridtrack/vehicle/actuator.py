"""Steering actuator: dead time, first-order lag and rate limit between command and road wheel."""

from __future__ import annotations

import math
from collections import deque

from hybridtrack.vehicle.params import VehicleParams


class SteeringActuator:
    """Turns a commanded road-wheel angle into the steering velocity the vehicle model takes.

    command --[dead time T_d]--> delta_d --[lag tau, rate limit]--> delta (integrated by the model)

    ``rate(delta)`` returns (delta_d - delta) / tau, clipped to the rate limit; the model's own
    constraint adds the angle limit.
    """

    def __init__(self, params: VehicleParams, dt: float, max_extra_delay: float = 0.0):
        self.params = params
        self.dt = dt
        self._delay = max(0, round(params.steer_dead_time / dt))
        self._room = max(0, round(max_extra_delay / dt))  # a fault may lengthen the dead time this much
        self.extra = 0  # [ticks] the dead time added now (a fault)
        self.rate_factor = 1.0  # the share of the rate limit available now (a fault)
        self.reset()

    def reset(self, delta: float = 0.0) -> None:
        n = self._delay + 1 + self._room
        self._queue: deque[float] = deque([delta] * n, maxlen=n)

    def degrade(self, extra_delay: float, rate_factor: float) -> None:
        """A steering fault now: ``extra_delay`` [s] more dead time (at most the ``max_extra_delay``
        it was built with), the rate limit times ``rate_factor``."""
        self.extra = min(max(round(extra_delay / self.dt), 0), self._room)
        self.rate_factor = min(max(rate_factor, 0.0), 1.0)

    def push(self, command: float) -> None:
        """Enter the command of this tick (called every tick; it leaves the queue T_d later)."""
        if not math.isfinite(command):
            raise ValueError(f"steering command must be finite, got {command}")
        limit = self.params.max_steer
        self._queue.append(min(max(command, -limit), limit))

    @property
    def delayed_command(self) -> float:
        return self._queue[-(self._delay + 1 + self.extra)]

    def rate(self, delta: float) -> float:
        p = self.params
        target = self.delayed_command
        r = (target - delta) / p.steer_lag if p.steer_lag > 0 else (target - delta) / self.dt
        limit = p.max_steer_rate * self.rate_factor
        return min(max(r, -limit), limit)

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

    def __init__(self, params: VehicleParams, dt: float):
        self.params = params
        self.dt = dt
        self._delay = max(0, round(params.steer_dead_time / dt))
        self.reset()

    def reset(self, delta: float = 0.0) -> None:
        self._queue: deque[float] = deque([delta] * (self._delay + 1), maxlen=self._delay + 1)

    def push(self, command: float) -> None:
        """Enter the command of this tick (called every tick; it leaves the queue T_d later)."""
        if not math.isfinite(command):
            raise ValueError(f"steering command must be finite, got {command}")
        limit = self.params.max_steer
        self._queue.append(min(max(command, -limit), limit))

    @property
    def delayed_command(self) -> float:
        return self._queue[0]

    def rate(self, delta: float) -> float:
        p = self.params
        target = self._queue[0]
        r = (target - delta) / p.steer_lag if p.steer_lag > 0 else (target - delta) / self.dt
        return min(max(r, -p.max_steer_rate), p.max_steer_rate)

"""The steering filters of the modified Pure pursuit (paper section III-C, Algorithm 2)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class PidFilter:
    """PID-based filter on the steering angle, with anti-windup.

    The filtered angle follows the raw pure-pursuit angle through a PID law on the difference
    (the paper adds it "to prevent sudden bouncing or shaking of the steering angle"):

        e = raw - out,  I = clamp(I + e dt, +-i_clamp),  out += (kp e + ki I + kd de/dt) dt

    kp [1/s] sets how fast the output follows (time constant ~ 1 / kp), the integral removes the
    lag on a steady curve, and the clamp is the anti-windup. The gains are per second, so the
    same values work at any control rate.
    """

    kp: float  # [1/s]
    ki: float  # [1/s^2]
    kd: float  # [-]
    dt: float  # [s] the control period
    i_clamp: float = 0.07  # [rad s]
    out: float = 0.0
    integral: float = 0.0
    previous_error: float = 0.0

    def reset(self, delta: float = 0.0) -> None:
        """Start at ``delta`` with no error (bumpless start)."""
        self.out, self.integral, self.previous_error = delta, 0.0, 0.0

    def __call__(self, raw: float, dt: float | None = None) -> float:
        """One step towards ``raw``; ``dt`` [s] since the last step (None: the configured period)."""
        dt = self.dt if dt is None else dt
        clamp = self.i_clamp
        e = raw - self.out
        i = self.integral + e * dt
        i = clamp if i > clamp else -clamp if i < -clamp else i  # min/max, without two calls a cycle
        self.integral = i
        deriv = (e - self.previous_error) / dt
        self.previous_error = e
        self.out += (self.kp * e + self.ki * i + self.kd * deriv) * dt
        return self.out


def rate_compensate(delta: float, previous: float, threshold: float) -> float:
    """Paper Algorithm 2: the steering may move at most ``threshold`` [rad] per cycle."""
    if delta - previous > threshold:
        return previous + threshold
    if previous - delta > threshold:
        return previous - threshold
    return delta

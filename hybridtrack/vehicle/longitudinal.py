"""Longitudinal control: follow the scenario's speed profile, braking ahead of slower zones."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybridtrack.maps.geometry import SAMPLE_SPACING


@dataclass(frozen=True)
class SpeedControllerParams:
    time_constant: float = 1.5  # [s] speed error closes with gain 1 / tau
    max_accel: float = 1.5  # [m/s^2] comfortable
    max_brake: float = 2.5  # [m/s^2] comfortable
    preview_brake: float = 1.2  # [m/s^2] planned deceleration toward a lower limit ahead
    mrm_decel: float = 2.0  # [m/s^2] minimal-risk stop
    cap_time: float = 0.2  # [s] a tracker's speed cap is closed on this fast (braking at most max_brake)


class SpeedController:
    def __init__(self, speed_limit: np.ndarray, params: SpeedControllerParams | None = None):
        self.p = params or SpeedControllerParams()
        # a profile that respects braking distance: v(s)^2 <= v_lim(s')^2 + 2 a (s' - s) for s' > s
        v2 = speed_limit.astype(float) ** 2
        out = v2.copy()
        step = 2.0 * self.p.preview_brake * SAMPLE_SPACING
        for i in range(len(out) - 2, -1, -1):
            out[i] = min(out[i], out[i + 1] + step)
        self.profile = np.sqrt(out)
        self._profile = self.profile.tolist()  # read every tick: a list is faster to index

    def target(self, s: float) -> float:
        i, last = round(s / SAMPLE_SPACING), len(self._profile) - 1
        return self._profile[0 if i < 0 else last if i > last else i]

    def accel(self, s: float, v: float, cap: float | None = None) -> float:
        """The longitudinal command toward the profile at s, and below ``cap`` [m/s] (a tracker's
        speed cap: it plans its own braking ahead, so it is followed closely) where one is asked for."""
        p = self.p
        a = (self.target(s) - v) / p.time_constant
        if cap is not None:
            a = min(a, (max(cap, 0.0) - v) / p.cap_time)
        return min(max(a, -p.max_brake), p.max_accel)

    def stop_accel(self, v: float) -> float:
        """Minimal-risk stop: constant deceleration, softened over the last few cm/s."""
        return -min(self.p.mrm_decel, max(v, 0.0) / 0.1)


__all__ = ["SpeedController", "SpeedControllerParams"]

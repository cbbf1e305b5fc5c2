"""Road geometry: straight, arc and clothoid segments integrated into a sampled reference line."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridtrack.units import wrap_angle

SAMPLE_SPACING = 0.1  # [m] spacing of the sampled reference line


@dataclass(frozen=True)
class Segment:
    """A piece of road with curvature varying linearly along it (+ = left turn).

    straight: curvature 0; arc: constant curvature +-1/R; clothoid: linear from start to end.
    """

    kind: str
    length: float  # [m]
    curvature_start: float  # [1/m]
    curvature_end: float  # [1/m]

    @staticmethod
    def straight(length: float) -> Segment:
        return Segment("straight", length, 0.0, 0.0)

    @staticmethod
    def arc(radius: float, angle: float, turn: str) -> Segment:
        """An arc of the given radius [m] turning by angle [rad] to 'left' or 'right'."""
        k = (1.0 if turn == "left" else -1.0) / radius
        return Segment("arc", radius * angle, k, k)

    @staticmethod
    def clothoid(length: float, curvature_start: float, curvature_end: float) -> Segment:
        return Segment("clothoid", length, curvature_start, curvature_end)


@dataclass(frozen=True)
class Polyline:
    """A reference line sampled every SAMPLE_SPACING metres: station, position, yaw, curvature."""

    s: np.ndarray  # [m]
    x: np.ndarray  # [m] UTM east
    y: np.ndarray  # [m] UTM north
    yaw: np.ndarray  # [rad] wrapped
    kappa: np.ndarray  # [1/m]

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @property
    def xy(self) -> np.ndarray:
        """(N, 2) positions, computed once and shared (read-only)."""
        cached = self.__dict__.get("_xy")
        if cached is None:
            cached = np.column_stack([self.x, self.y])
            cached.flags.writeable = False
            object.__setattr__(self, "_xy", cached)
        return cached

    def offset(self, lateral: np.ndarray | float) -> np.ndarray:
        """Points at a signed lateral offset [m] (+ = left) from the line, shape (N, 2)."""
        lat = np.broadcast_to(np.asarray(lateral, dtype=float), self.s.shape)
        return np.column_stack([self.x - lat * np.sin(self.yaw), self.y + lat * np.cos(self.yaw)])


def integrate(segments: list[Segment], x0: float, y0: float, yaw0: float,
              ds: float = SAMPLE_SPACING) -> Polyline:
    """Integrate the segments from the pose (x0, y0, yaw0) into a sampled Polyline.

    Heading is integrated exactly (curvature is piecewise linear); position uses the chord at the
    mean heading of each sample step, exact for arcs up to O(ds^2 kappa^2).
    """
    if not segments:
        raise ValueError("a road needs at least one segment")
    total = sum(seg.length for seg in segments)
    if not total >= ds:
        raise ValueError(f"a road of {total:.4g} m is shorter than one sample step ({ds:g} m)")
    # samples exactly ds apart (station = index * ds), the last one at the end of the road
    s = np.arange(int(math.floor(total / ds - 1e-9)) + 1) * ds
    s = np.append(s, total) if total - s[-1] > 1e-9 else s
    n = len(s)
    kappa = np.empty(n)
    theta = np.empty(n)  # unwrapped heading
    bounds = np.cumsum([0.0] + [seg.length for seg in segments])
    heading_at_start = yaw0
    for i, seg in enumerate(segments):
        lo, hi = bounds[i], bounds[i + 1]
        mask = (s >= lo) & (s <= hi) if i == len(segments) - 1 else (s >= lo) & (s < hi)
        u = s[mask] - lo
        dk = (seg.curvature_end - seg.curvature_start) / seg.length
        kappa[mask] = seg.curvature_start + dk * u
        theta[mask] = heading_at_start + seg.curvature_start * u + 0.5 * dk * u**2
        heading_at_start += seg.curvature_start * seg.length + 0.5 * dk * seg.length**2
    step = np.diff(s)
    mid = 0.5 * (theta[1:] + theta[:-1])
    # chord length of a circular step: ds * sinc(dtheta / 2)
    dtheta = np.diff(theta)
    chord = step * np.sinc(dtheta / (2.0 * math.pi))
    x = np.concatenate([[x0], x0 + np.cumsum(chord * np.cos(mid))])
    y = np.concatenate([[y0], y0 + np.cumsum(chord * np.sin(mid))])
    return Polyline(s=s, x=x, y=y, yaw=wrap_angle(theta), kappa=kappa)

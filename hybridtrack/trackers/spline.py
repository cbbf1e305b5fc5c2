"""Cubic-spline resampling of a path (the Stanley path processing, paper Fig. 13).

The HD map's 30 points are spaced evenly (1 m along the route). For evenly spaced points the
natural cubic spline is a fixed linear operator of the points: the second derivatives solve
M[i-1] + 4 M[i] + M[i+1] = 6 (P[i+1] - 2 P[i] + P[i-1]) / h^2 with M = 0 at both ends, and each
sample is a fixed combination of P and M. So the whole resampling (and its derivative, for the
yaw) is one precomputed matrix per point count, applied with one product. Uneven points go
through ``scipy.interpolate.CubicSpline`` on the chord length, with the same natural ends.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.interpolate import CubicSpline


@lru_cache(maxsize=8)
def _operators(n: int, per_segment: int) -> tuple[np.ndarray, np.ndarray]:
    """(B, D): samples = B @ P and d(samples)/d(index) = D @ P for n evenly spaced points."""
    # M = A^-1 (6 * second differences of P), natural ends
    a = np.zeros((n, n))
    rhs = np.zeros((n, n))
    a[0, 0] = a[-1, -1] = 1.0
    for i in range(1, n - 1):
        a[i, i - 1 : i + 2] = (1.0, 4.0, 1.0)
        rhs[i, i - 1 : i + 2] = (6.0, -12.0, 6.0)
    m_of_p = np.linalg.solve(a, rhs)  # (n, n)
    taus = np.arange(per_segment) / per_segment
    rows_b, rows_d = [], []
    for i in range(n - 1):
        for tau in taus:
            b = np.zeros(n)
            d = np.zeros(n)
            b[i], b[i + 1] = 1.0 - tau, tau
            d[i], d[i + 1] = -1.0, 1.0
            bm = np.zeros(n)
            dm = np.zeros(n)
            bm[i], bm[i + 1] = ((1 - tau) ** 3 - (1 - tau)) / 6.0, (tau**3 - tau) / 6.0
            dm[i], dm[i + 1] = -(3 * (1 - tau) ** 2 - 1) / 6.0, (3 * tau**2 - 1) / 6.0
            rows_b.append(b + bm @ m_of_p)
            rows_d.append(d + dm @ m_of_p)
    last = np.zeros(n)
    last[-1] = 1.0
    dlast = np.zeros(n)
    dlast[-2], dlast[-1] = -1.0, 1.0
    dlast += np.array([0.0] * (n - 2) + [1.0 / 6.0, 2.0 / 6.0]) @ m_of_p
    rows_b.append(last)
    rows_d.append(dlast)
    return np.array(rows_b), np.array(rows_d)


def resample(points: np.ndarray, step: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 2) -> (samples (M, 2) every ``step`` metres along a natural cubic spline, yaw (M,))."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    h = float(seg.mean())
    per_segment = max(1, round(h / step))
    if np.all(np.abs(seg - h) <= 0.02 * h):
        b, d = _operators(len(points), per_segment)
        samples = b @ points
        deriv = d @ points
        return samples, np.arctan2(deriv[:, 1], deriv[:, 0])
    s = np.concatenate([[0.0], np.cumsum(seg)])
    spline = CubicSpline(s, points, bc_type="natural")
    grid = np.arange(0.0, s[-1], step)
    samples = spline(grid)
    deriv = spline(grid, 1)
    return samples, np.arctan2(deriv[:, 1], deriv[:, 0])

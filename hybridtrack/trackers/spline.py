"""Cubic-spline resampling of a path (the Stanley path processing, paper Fig. 13).

The HD map's 30 points are spaced evenly (1 m along the route). For evenly spaced points the
natural cubic spline is a fixed linear operator of the points: the second derivatives solve
M[i-1] + 4 M[i] + M[i+1] = 6 (P[i+1] - 2 P[i] + P[i-1]) / h^2 with M = 0 at both ends, and each
sample is a fixed combination of P and M. So the whole resampling (and its derivative, for the
yaw) is one precomputed matrix per point count, applied with one product. Uneven points go
through ``scipy.interpolate.CubicSpline`` on the chord length, with the same natural ends.

``nearest_sample`` is Stanley's nearest-point search: the map point nearest to the query, then
every 0.1 m sample of the two segments beside it, in one compiled loop (numba) that makes only
the second derivatives it needs: the search runs every cycle and a numpy call costs microseconds.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from hybridtrack.jit import jit


@lru_cache(maxsize=8)
def _second_derivatives(n: int) -> np.ndarray:
    """The (n, n) matrix that maps n evenly spaced points to the natural spline's M (index units)."""
    a = np.zeros((n, n))
    rhs = np.zeros((n, n))
    a[0, 0] = a[-1, -1] = 1.0
    for i in range(1, n - 1):
        a[i, i - 1 : i + 2] = (1.0, 4.0, 1.0)
        rhs[i, i - 1 : i + 2] = (6.0, -12.0, 6.0)
    return np.linalg.solve(a, rhs)


@lru_cache(maxsize=8)
def _operators(n: int, per_segment: int) -> tuple[np.ndarray, np.ndarray]:
    """(B, D): samples = B @ P and d(samples)/d(index) = D @ P for n evenly spaced points."""
    m_of_p = _second_derivatives(n)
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


def is_even(points: np.ndarray, seg: np.ndarray | None = None) -> bool:
    """The points are evenly spaced (every spacing within 2 % of the mean): the fixed-operator case."""
    seg = np.hypot(*np.diff(points, axis=0).T) if seg is None else seg
    h = float(seg.mean())
    return bool(np.all(np.abs(seg - h) <= 0.02 * h))


def resample(points: np.ndarray, step: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 2) -> (samples (M, 2) every ``step`` metres along a natural cubic spline, yaw (M,))."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    h = float(seg.mean())
    per_segment = max(1, round(h / step))
    if is_even(points, seg):
        b, d = _operators(len(points), per_segment)
        samples = b @ points
        deriv = d @ points
        return samples, np.arctan2(deriv[:, 1], deriv[:, 0])
    s = np.concatenate([[0.0], np.cumsum(seg)])
    from scipy.interpolate import CubicSpline  # (only for uneven points: scipy costs 0.3 s to import)

    spline = CubicSpline(s, points, bc_type="natural")
    grid = np.arange(0.0, s[-1], step)
    samples = spline(grid)
    deriv = spline(grid, 1)
    return samples, np.arctan2(deriv[:, 1], deriv[:, 0])


def nearest_sample(points: np.ndarray, x: float, y: float, step: float = 0.1,
                   near: int | None = None, first: int = 0, n: int | None = None) -> tuple[float, float, float]:
    """(x, y, yaw) of the sample nearest to (x, y) of the ``step`` resampling of evenly spaced
    ``points`` (N, 2): the same sample as ``resample`` and a search over all its samples give.

    ``near``: the index of a point known to be close (only its neighbours are compared);
    ``first``, ``n``: the points are points[first : first + n] (a window: no slice is made).
    """
    n = len(points) - first if n is None else n
    lo, hi = (0, n) if near is None else (max(near - 4, 0), min(near + 5, n))
    return _nearest(points, first, _second_derivatives(n), float(x), float(y), float(step), lo, hi)


@jit
def _nearest(rows, first, m_of_p, x, y, step, lo, hi):
    points = rows[first : first + m_of_p.shape[0]]  # a view inside the kernel costs nothing
    n = points.shape[0]
    per = max(1, int(round(math.hypot(points[1, 0] - points[0, 0], points[1, 1] - points[0, 1]) / step)))
    j, best = lo, np.inf
    for i in range(lo, hi):  # the nearest map point
        d = (points[i, 0] - x) ** 2 + (points[i, 1] - y) ** 2
        if d < best:
            j, best = i, d
    first = max(j - 1, 0)
    last = min(j + 1, n - 1)  # the samples of the segments first..last
    m = np.zeros((last - first + 1, 2))
    for r in range(first, last + 1):
        for c in range(n):
            m[r - first, 0] += m_of_p[r, c] * points[c, 0]
            m[r - first, 1] += m_of_p[r, c] * points[c, 1]
    best = np.inf
    bx = by = bdx = bdy = 0.0
    for seg in range(first, last):
        k = seg - first
        for q in range(per + 1 if seg == last - 1 else per):
            t = q / per
            u = 1.0 - t
            c0, c1 = (u * u * u - u) / 6.0, (t * t * t - t) / 6.0
            sx = u * points[seg, 0] + t * points[seg + 1, 0] + c0 * m[k, 0] + c1 * m[k + 1, 0]
            sy = u * points[seg, 1] + t * points[seg + 1, 1] + c0 * m[k, 1] + c1 * m[k + 1, 1]
            d = (sx - x) ** 2 + (sy - y) ** 2
            if d < best:
                d0, d1 = -(3.0 * u * u - 1.0) / 6.0, (3.0 * t * t - 1.0) / 6.0
                best, bx, by = d, sx, sy
                bdx = points[seg + 1, 0] - points[seg, 0] + d0 * m[k, 0] + d1 * m[k + 1, 0]
                bdy = points[seg + 1, 1] - points[seg, 1] + d0 * m[k, 1] + d1 * m[k + 1, 1]
    return bx, by, math.atan2(bdy, bdx)

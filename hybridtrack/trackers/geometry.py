"""Path geometry shared by the trackers (paper section III-C/D, SPEC section 6).

Pure functions, metres and radians, vehicle frame = rear-axle origin, x forward, y left.
"""

from __future__ import annotations

import math

import numpy as np

from hybridtrack.errors import PathError
from hybridtrack.geo import world_to_vehicle
from hybridtrack.jit import jit
from hybridtrack.units import KMH_PER_MPS

LD_MIN, LD_MAX = 2.0, 29.0  # [m] clamp of the look-ahead distance (SPEC section 6); the sigmoid
# stays within [16.1, 24) m at every speed, so the clamp never binds: it is kept as SPEC states it


def lookahead_distance(v: float) -> float:
    """Velocity-dependent look-ahead [m] (paper eq. 2 in metres, with the sigmoid of the authors' code).

        ld(v) = 19 + 10 * (sigmoid((v_kmh - 20) / 15) - 0.5), clamped to [2, 29] m

    (16.1 m at a standstill, below 24 m at any speed: the clamp never binds)

    >>> round(lookahead_distance(20 / 3.6), 6)
    19.0
    """
    z = (v * KMH_PER_MPS - 20.0) / 15.0
    ld = 19.0 + 10.0 * (1.0 / (1.0 + math.exp(-z)) - 0.5)
    return LD_MIN if ld < LD_MIN else LD_MAX if ld > LD_MAX else ld


MAX_SPACING = 100.0  # [m] the farthest apart two consecutive points of a path to track may be


def check_path(path: np.ndarray, name: str = "path") -> np.ndarray:
    """A (N, 2) float path with N >= 2, finite, without repeated consecutive points, none more than
    MAX_SPACING apart; else PathError."""
    try:
        p = path if isinstance(path, np.ndarray) and path.dtype == np.float64 else np.asarray(path, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PathError(f"{name} must be an (N, 2) array of numbers ({exc})") from exc
    if p.ndim != 2 or p.shape[1] != 2:
        raise PathError(f"{name} must have shape (N, 2), got {p.shape}")
    if len(p) < 2:
        raise PathError(f"{name} needs at least two points, got {len(p)}")
    with np.errstate(over="ignore", invalid="ignore"):  # huge or non-finite coordinates: refused below
        d = p[1:] - p[:-1]
        squared = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
    shortest = float(np.min(squared))  # NaN anywhere makes this NaN
    if not shortest > 1e-12:
        if not np.isfinite(p).all():
            raise PathError(f"{name} contains NaN or infinite coordinates")
        raise PathError(f"{name} has repeated consecutive points")
    longest = float(np.max(squared))
    if longest > MAX_SPACING**2:
        raise PathError(f"{name} has points {math.sqrt(longest):.4g} m apart; a path to track needs them at most "
                        f"{MAX_SPACING:g} m apart")
    return p


def target_point(path, ld: float, shift_x: float = 0.0, pose: tuple[float, float, float] | None = None,
                 start: int = 0) -> tuple[float, float]:
    """The point at distance ``ld`` from the rear axle, interpolated between the two path points
    that bracket ``ld`` (paper: vision path processing). Beyond the path's end: its last point.

    ``path`` ((N, 2), N >= 2, near to far) is in the vehicle frame, read as shifted back by
    ``shift_x`` metres (the distance driven since it was measured); or, with ``pose`` = (x, y, yaw)
    of the rear axle, in the world frame. ``start``: an index known to lie inside the circle (for
    a map path whose points are 1 m apart from the rear axle on, about ld - 3), where the scan
    begins. Returns the target in the vehicle frame.
    """
    p = path if isinstance(path, np.ndarray) and path.dtype == np.float64 else np.asarray(path, dtype=float)
    if pose is None:
        return _target(p, 0, len(p), ld, 1.0, 0.0, shift_x, 0.0, start)
    return _target(p, 0, len(p), ld, math.cos(pose[2]), math.sin(pose[2]), pose[0], pose[1], start)


@jit
def _target(rows, lo, hi, ld, c, s, ox, oy, start):
    """target_point's scan over the path rows[lo:hi] (a window of a longer array: no slice made).
    Distances from the rear axle do not depend on the frame, so the bracket is found on the raw
    offsets from (ox, oy) and only the target is rotated (c, s)."""
    n = hi - lo
    k0, first = 0, True
    pdx = pdy = pd = 0.0
    if start > 0:
        i = lo + min(start, n - 1)
        pdx, pdy = rows[i, 0] - ox, rows[i, 1] - oy
        pd = math.hypot(pdx, pdy)
        if pd < ld:
            k0, first = i + 1 - lo, False
        else:  # the hint was wrong: scan from the beginning
            pdx = pdy = pd = 0.0
    for k in range(lo + k0, hi):
        dx, dy = rows[k, 0] - ox, rows[k, 1] - oy
        qd = math.hypot(dx, dy)
        if qd >= ld:
            if first:  # the path starts beyond the circle: interpolate on its first segment
                nx, ny = rows[lo + 1, 0] - ox, rows[lo + 1, 1] - oy
                nd = math.hypot(nx, ny)
                a = 0.0 if nd == qd else min(max((ld - qd) / (nd - qd), 0.0), 1.0)
                wx, wy = dx + a * (nx - dx), dy + a * (ny - dy)
            else:
                a = (ld - pd) / (qd - pd)
                wx, wy = pdx + a * (dx - pdx), pdy + a * (dy - pdy)
            return c * wx + s * wy, c * wy - s * wx
        pdx, pdy, pd, first = dx, dy, qd, False
    return c * pdx + s * pdy, c * pdy - s * pdx  # the path ends inside the circle: aim at its end


def pure_pursuit_angle(tx: float, ty: float, wheelbase: float) -> float:
    """delta = atan(2 L sin(alpha) / ld) (paper eq. 1), alpha the angle from the heading to the target."""
    ld = math.hypot(tx, ty)
    if ld < 1e-6:
        raise PathError("target point at the rear axle: no pure-pursuit angle")
    alpha = math.atan2(ty, tx)
    return math.atan(2.0 * wheelbase * math.sin(alpha) / ld)


def paper_pixel_transform(path_xy: np.ndarray, global_x: float, global_y: float, yaw_deg: float,
                          scale: float = 10.0) -> np.ndarray:
    """The paper's equations 5-6: a UTM path -> the 300 x 300 px frame of the vision path.

    The printed equations repeat the cosine-sine term in both lines (a typo); this is the
    rotation they mean. With the heading along the image's up axis and 10 px/m::

        new_x = 150 - scale * (lateral offset to the left)    (column, right = +)
        new_y = 300 - scale * (distance ahead)                (row, down = +)

    where (ahead, left) is (path - vehicle) rotated by -yaw. ``yaw_deg`` is counter-clockwise from
    east in degrees, as in the paper's code.
    """
    v = world_to_vehicle(np.asarray(path_xy, dtype=float), global_x, global_y, math.radians(yaw_deg))
    return np.column_stack([150.0 - scale * v[:, 1], 300.0 - scale * v[:, 0]])

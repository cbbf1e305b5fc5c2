"""Units and angles: every conversion of the package lives here.

Inside the library everything is SI (m, s, rad, m/s). Degrees and km/h appear only at the
edges (CLI tables, reports, NMEA) and are converted with these functions.
"""

from __future__ import annotations

import math

import numpy as np

KMH_PER_MPS = 3.6
KNOTS_PER_MPS = 1.0 / 0.514444
G = 9.81  # [m/s^2] standard gravity, as in CommonRoad's vehicle models


def wrap_angle(angle):
    """Wrap an angle [rad] (scalar or array) to the interval (-pi, pi].

    >>> wrap_angle(math.pi)
    3.141592653589793
    >>> wrap_angle(-math.pi)
    3.141592653589793
    >>> round(wrap_angle(3 * math.pi / 2), 12)
    -1.570796326795
    """
    if isinstance(angle, float | int):
        if -math.pi < angle <= math.pi:
            return float(angle)
        w = math.fmod(angle + math.pi, 2.0 * math.pi)
        w = w + 2.0 * math.pi if w < 0 else w  # [0, 2 pi)
        w -= math.pi
        return math.pi if w <= -math.pi else w
    a = np.asarray(angle, dtype=float)
    w = np.mod(a + np.pi, 2.0 * np.pi) - np.pi  # [-pi, pi)
    w = np.where(w <= -np.pi, w + 2.0 * np.pi, w)  # -> (-pi, pi]
    w = np.where((a > -np.pi) & (a <= np.pi), a, w)  # in range: exactly unchanged
    if w.ndim == 0:
        return float(w)
    return w


def deg(rad):
    """Radians -> degrees (edges only)."""
    return np.degrees(rad) if isinstance(rad, np.ndarray) else math.degrees(rad)


def kmh_to_mps(kmh: float) -> float:
    return kmh / KMH_PER_MPS


def mps_to_kmh(mps: float) -> float:
    return mps * KMH_PER_MPS


def mps_to_knots(mps: float) -> float:
    return mps * KNOTS_PER_MPS


def knots_to_mps(knots: float) -> float:
    return knots / KNOTS_PER_MPS


def yaw_to_course_deg(yaw: float) -> float:
    """Yaw (CCW from east, rad) -> course over ground (clockwise from north, deg in [0, 360))."""
    return (90.0 - math.degrees(yaw)) % 360.0


def course_deg_to_yaw(course_deg: float) -> float:
    """Course over ground (clockwise from north, deg) -> yaw (CCW from east, rad, wrapped)."""
    return wrap_angle(math.radians(90.0 - course_deg))

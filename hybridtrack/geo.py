"""World frame: UTM (x = east, y = north, metres) <-> WGS84 (lat, lon in degrees), via pyproj
(imported on the first conversion: the trackers import this module and must stay light); grid
north <-> true north (the meridian convergence); and world -> vehicle frame (x forward, y left,
at the rear axle).

North (SPEC section 13). A yaw in the world frame is measured from UTM grid east; a ROS
orientation (REP 103, ENU) from true east, and an NMEA course over ground clockwise from true
north. The grid is turned against the meridians by the meridian convergence gamma (pyproj's
``Proj.get_factors(lon, lat).meridian_convergence``), so at one point::

    yaw_grid = yaw_true + gamma        course_true = 90 deg - yaw_true

(gamma < 0 west of the zone's central meridian in the northern hemisphere: -0.32 deg at the
DGIST campus, 128.45 E in zone 52 whose meridian is 129 E). Every heading is converted once,
where it enters or leaves the library.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from hybridtrack.units import course_deg_to_yaw, wrap_angle, yaw_to_course_deg

DEFAULT_UTM_ZONE = 52  # DGIST campus, near 35.70 N, 128.45 E
DEFAULT_NORTH = True


@lru_cache(maxsize=16)
def _transformers(zone: int, north: bool):
    from pyproj import CRS, Transformer

    utm = CRS.from_dict({"proj": "utm", "zone": zone, "south": not north, "ellps": "WGS84"})
    wgs84 = CRS.from_epsg(4326)
    fwd = Transformer.from_crs(wgs84, utm, always_xy=True)
    inv = Transformer.from_crs(utm, wgs84, always_xy=True)
    return fwd, inv


def utm_zone_of(lon: float) -> int:
    """The standard 6-degree UTM zone number of a longitude (deg)."""
    return int((lon + 180.0) // 6.0) % 60 + 1


def wgs84_to_utm(lat, lon, zone: int = DEFAULT_UTM_ZONE, north: bool = DEFAULT_NORTH):
    """(lat, lon) in degrees -> (x east, y north) in metres of the given UTM zone."""
    fwd, _ = _transformers(zone, north)
    return fwd.transform(lon, lat)


def utm_to_wgs84(x, y, zone: int = DEFAULT_UTM_ZONE, north: bool = DEFAULT_NORTH):
    """(x east, y north) in metres of the given UTM zone -> (lat, lon) in degrees."""
    _, inv = _transformers(zone, north)
    lon, lat = inv.transform(x, y)
    return lat, lon


@lru_cache(maxsize=16)
def _proj(zone: int, north: bool):
    from pyproj import Proj

    return Proj(proj="utm", zone=zone, south=not north, ellps="WGS84")


def meridian_convergence(lat: float, lon: float, zone: int = DEFAULT_UTM_ZONE, north: bool = DEFAULT_NORTH) -> float:
    """gamma [rad] at (lat, lon) [deg] in the given UTM zone: the grid yaw of true east, so that
    ``yaw_grid = yaw_true + gamma``."""
    if not (math.isfinite(lat) and math.isfinite(lon)):
        raise ValueError(f"meridian convergence needs a finite latitude and longitude, got ({lat}, {lon})")
    return math.radians(float(_proj(zone, north).get_factors(lon, lat).meridian_convergence))


def meridian_convergence_utm(x: float, y: float, zone: int = DEFAULT_UTM_ZONE, north: bool = DEFAULT_NORTH) -> float:
    """gamma [rad] at a UTM point (x east, y north) [m] of the zone."""
    lat, lon = utm_to_wgs84(x, y, zone, north)
    return meridian_convergence(float(lat), float(lon), zone, north)


class ConvergenceGrid:
    """The meridian convergence gamma [rad] of a UTM zone at a point (x east, y north) [m]:
    ``yaw_grid = yaw_true + gamma``.

    pyproj's value (``meridian_convergence_utm``: the inverse projection, then
    ``Proj.get_factors``) costs about 65 us, too much for every 100 Hz IMU message of a recording
    (which spends some 40 us a message in all, docs/recording.md), and needless: gamma is smooth
    in the grid. It is about ``dlambda sin(phi)``, ``dlambda = x' / (N cos(phi))`` with x' the
    offset from the central meridian, so it is nearly linear in x', and its curvature is mostly
    the x' y term. Here gamma is pyproj's, exactly, at the corners of square cells of ``cell_m``
    (each corner computed once, then kept), interpolated bilinearly inside a cell (u, v the
    point's fractions of the cell from its corner (i, j))::

        gamma = (1-u)(1-v) g(i,j) + u(1-v) g(i+1,j) + (1-u)v g(i,j+1) + uv g(i+1,j+1)

    exact for 1, x, y and x y, and off by at most ``cell_m^2 / 8 (|g_xx| + |g_yy|)`` otherwise:
    measured at most 1.2e-9 rad with 1 km cells (60 N at a zone's edge, gamma -3.03 deg; 5e-11
    rad at the DGIST campus), against 1.7e-4 rad for the 0.01 deg an RMC course is written to. A
    pure function of the point (not of the order of the calls), so runs stay bit-for-bit
    deterministic; about 1.5 us a call.

    Examples
    --------
    >>> x, y = wgs84_to_utm(35.70, 128.45, 52)
    >>> gamma = ConvergenceGrid(52)(x, y)
    >>> round(math.degrees(gamma), 4), abs(gamma - meridian_convergence_utm(x, y, 52)) < 1e-9
    (-0.321, True)
    """

    def __init__(self, zone: int, north: bool = DEFAULT_NORTH, cell_m: float = 1000.0):
        if isinstance(zone, bool) or not (isinstance(zone, int | np.integer) and 1 <= zone <= 60):
            raise ValueError(f"UTM zone must be an integer 1..60, got {zone!r}")
        if not (math.isfinite(cell_m) and cell_m > 0.0):
            raise ValueError(f"convergence grid cell must be a positive length [m], got {cell_m!r}")
        self.zone, self.north, self.cell_m = int(zone), bool(north), float(cell_m)
        self._corners: dict[tuple[int, int], float] = {}

    def _corner(self, i: int, j: int) -> float:
        gamma = self._corners.get((i, j))
        if gamma is None:
            gamma = self._corners[(i, j)] = meridian_convergence_utm(i * self.cell_m, j * self.cell_m, self.zone,
                                                                     self.north)
        return gamma

    def __call__(self, x: float, y: float) -> float:
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"meridian convergence needs a finite UTM point, got ({x}, {y})")
        u, v = x / self.cell_m, y / self.cell_m
        i, j = math.floor(u), math.floor(v)
        fu, fv = u - i, v - j
        c = self._corner
        return ((c(i, j) * (1.0 - fu) + c(i + 1, j) * fu) * (1.0 - fv)
                + (c(i, j + 1) * (1.0 - fu) + c(i + 1, j + 1) * fu) * fv)


def true_to_grid_yaw(yaw_true: float, gamma: float) -> float:
    """A yaw from true east (ENU, REP 103) [rad] -> a yaw from grid east [rad], wrapped."""
    return wrap_angle(yaw_true + gamma)


def grid_to_true_yaw(yaw_grid: float, gamma: float) -> float:
    """A yaw from grid east [rad] -> a yaw from true east (ENU, REP 103) [rad], wrapped."""
    return wrap_angle(yaw_grid - gamma)


def course_to_grid_yaw(course_deg: float, gamma: float) -> float:
    """A course over ground [deg, clockwise from true north] (NMEA RMC/VTG) -> grid yaw [rad]."""
    return true_to_grid_yaw(course_deg_to_yaw(course_deg), gamma)


def grid_yaw_to_course(yaw_grid: float, gamma: float) -> float:
    """A grid yaw [rad] -> a course over ground [deg, clockwise from true north, in [0, 360)]."""
    return yaw_to_course_deg(grid_to_true_yaw(yaw_grid, gamma))


def fix_to_utm(fix, zone: int) -> tuple[float, float]:
    """The antenna position of a fix in UTM metres (the last few conversions are remembered:
    trackers running faster than the receiver read the same fix again)."""
    if not fix.has_position:
        raise ValueError("fix has no position")
    if fix.utm is not None:
        return fix.utm
    return _utm(fix.lat, fix.lon, zone)


@lru_cache(maxsize=8)
def _utm(lat: float, lon: float, zone: int) -> tuple[float, float]:
    x, y = wgs84_to_utm(lat, lon, zone)
    return float(x), float(y)


def world_to_vehicle(points: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    """UTM points (N, 2) -> vehicle frame of a rear axle at (x, y) with ``yaw``: the proper 2-D
    rotation of (path - vehicle)."""
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = points[:, 0] - x, points[:, 1] - y
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy])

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

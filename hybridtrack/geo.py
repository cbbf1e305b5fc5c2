"""World frame: UTM (x = east, y = north, metres) <-> WGS84 (lat, lon in degrees), via pyproj
(imported on the first conversion: the trackers import this module and must stay light); and
world -> vehicle frame (x forward, y left, at the rear axle)."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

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

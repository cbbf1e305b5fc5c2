import math

import numpy as np
import pytest

from hybridtrack.geo import utm_to_wgs84, utm_zone_of, wgs84_to_utm
from hybridtrack.units import (
    course_deg_to_yaw,
    kmh_to_mps,
    knots_to_mps,
    mps_to_kmh,
    mps_to_knots,
    wrap_angle,
    yaw_to_course_deg,
)


@pytest.mark.parametrize(
    ("angle", "expected"),
    [
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3 * math.pi, math.pi),
        (-3 * math.pi, math.pi),
        (2 * math.pi, 0.0),
        (-2 * math.pi, 0.0),
        (4 * math.pi + 0.5, 0.5),
        (1.5 * math.pi, -0.5 * math.pi),
        (0.0, 0.0),
    ],
)
def test_wrap_angle_known_values(angle, expected):
    assert wrap_angle(angle) == pytest.approx(expected, abs=1e-12)
    assert wrap_angle(np.array([angle]))[0] == pytest.approx(expected, abs=1e-12)


def test_wrap_angle_keeps_tiny_and_in_range_values_exactly():
    eps = np.finfo(float).eps
    for a in (eps, -eps, 1e-300, math.pi - eps, -math.pi + 4 * eps):
        assert wrap_angle(a) == a
        assert wrap_angle(np.array([a]))[0] == a


def test_wrap_angle_range_on_many_values():
    a = np.linspace(-50, 50, 100001)
    w = wrap_angle(a)
    assert np.all(w > -math.pi) and np.all(w <= math.pi)
    assert np.allclose(np.cos(w), np.cos(a)) and np.allclose(np.sin(w), np.sin(a))
    scalar = np.array([wrap_angle(float(x)) for x in a[::997]])
    assert np.allclose(scalar, w[::997], atol=1e-12)


def test_unit_round_trips():
    assert mps_to_kmh(kmh_to_mps(40.0)) == pytest.approx(40.0)
    assert kmh_to_mps(36.0) == pytest.approx(10.0)
    assert knots_to_mps(mps_to_knots(12.3)) == pytest.approx(12.3)
    assert mps_to_knots(0.514444) == pytest.approx(1.0)


def test_course_and_yaw_are_the_same_direction():
    assert yaw_to_course_deg(0.0) == pytest.approx(90.0)  # east
    assert yaw_to_course_deg(math.pi / 2) == pytest.approx(0.0)  # north
    assert yaw_to_course_deg(-math.pi / 2) == pytest.approx(180.0)  # south
    for yaw in np.linspace(-3.1, 3.1, 13):
        assert course_deg_to_yaw(yaw_to_course_deg(yaw)) == pytest.approx(yaw)


def test_utm_round_trip_and_zone_of_dgist():
    assert utm_zone_of(128.45) == 52
    x, y = wgs84_to_utm(35.70, 128.45)
    assert 400_000 < x < 500_000 and 3_900_000 < y < 4_000_000
    lat, lon = utm_to_wgs84(x, y)
    assert lat == pytest.approx(35.70, abs=1e-9) and lon == pytest.approx(128.45, abs=1e-9)
    # one metre north is 1 m in y
    x2, y2 = wgs84_to_utm(35.70 + 1.0 / 111_000.0, 128.45)
    assert y2 - y == pytest.approx(1.0, rel=0.01)

import math

import numpy as np
import pytest

from hybridtrack.maps.geometry import Segment, integrate


def test_arc_has_the_given_radius_and_turn():
    line = integrate([Segment.arc(53.0, math.pi / 2, "right")], 0.0, 0.0, 0.0)
    assert line.length == pytest.approx(53.0 * math.pi / 2)
    # centre of a right turn from the origin heading east is (0, -53)
    r = np.hypot(line.x - 0.0, line.y + 53.0)
    assert np.allclose(r, 53.0, atol=1e-6)
    assert line.yaw[-1] == pytest.approx(-math.pi / 2)
    assert np.allclose(line.kappa, -1 / 53.0)


def test_straight_and_clothoid_headings():
    line = integrate([Segment.straight(10.0), Segment.clothoid(20.0, 0.0, 0.02)], 5.0, 7.0, 0.3)
    assert (line.x[0], line.y[0]) == (5.0, 7.0)
    # heading change of a clothoid: (k0 + k1) / 2 * length
    assert line.yaw[-1] == pytest.approx(0.3 + 0.01 * 20.0)
    steps = np.hypot(np.diff(line.x), np.diff(line.y))
    assert np.allclose(steps, 0.1, atol=1e-6)


def test_offset_points_are_at_the_lateral_distance():
    line = integrate([Segment.arc(20.0, math.pi, "left")], 0.0, 0.0, 0.0)
    left = line.offset(1.5)
    assert np.allclose(np.hypot(left[:, 0], left[:, 1] - 20.0), 18.5, atol=1e-6)


def test_no_segments_is_an_error():
    with pytest.raises(ValueError, match="at least one segment"):
        integrate([], 0, 0, 0)

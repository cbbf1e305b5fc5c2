import math

import numpy as np
import pytest

from hybridtrack.errors import PathError
from hybridtrack.trackers.filters import PidFilter, rate_compensate
from hybridtrack.trackers.geometry import (
    check_path,
    lookahead_distance,
    paper_pixel_transform,
    pure_pursuit_angle,
    target_point,
    world_to_vehicle,
)
from hybridtrack.trackers.spline import resample


@pytest.mark.parametrize(("kmh", "expected"), [(20.0, 19.0), (0.0, 19 + 10 * (1 / (1 + math.exp(4 / 3)) - 0.5)),
                                               (35.0, 19 + 10 * (1 / (1 + math.exp(-1)) - 0.5)), (300.0, 24.0)])
def test_lookahead_is_the_sigmoid(kmh, expected):
    assert lookahead_distance(kmh / 3.6) == pytest.approx(expected)


def test_the_lookahead_spans_16_to_24_m_so_specs_clamp_never_binds():
    ld = [lookahead_distance(v) for v in np.linspace(0.0, 100.0, 1001)]
    assert min(ld) == pytest.approx(16.086, abs=1e-3) and max(ld) < 24.0


def test_lookahead_grows_with_speed():
    ld = [lookahead_distance(v) for v in np.linspace(0, 40, 50)]
    assert all(b >= a for a, b in zip(ld, ld[1:], strict=False))


def test_target_point_is_interpolated_between_the_bracketing_points():
    path = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [30.0, 0.0]])
    assert target_point(path, 15.0) == pytest.approx((15.0, 0.0))
    assert target_point(path, 40.0) == pytest.approx((30.0, 0.0))  # beyond the end: the last point
    lateral = np.array([[5.0, 1.0], [15.0, 1.0]])
    tx, ty = target_point(lateral, 10.0)
    assert math.hypot(tx, ty) == pytest.approx(10.0, abs=0.05) and ty == 1.0  # linear in distance
    # a world-frame path read through a pose equals the vehicle-frame path
    pose = (100.0, 50.0, 0.7)
    world = np.column_stack([100 + np.cos(0.7) * path[:, 0] - np.sin(0.7) * path[:, 1],
                             50 + np.sin(0.7) * path[:, 0] + np.cos(0.7) * path[:, 1]])
    assert target_point(world, 15.0, pose=pose) == pytest.approx((15.0, 0.0))
    assert target_point(path, 15.0, shift_x=2.0) == pytest.approx((15.0, 0.0))


def test_the_compiled_target_scan_is_the_python_one():
    from hybridtrack.trackers.geometry import _target

    rng = np.random.default_rng(1)
    for k in range(300):
        n = int(rng.integers(2, 35))
        rows = np.cumsum(rng.normal(0.8, 0.6, (n + 10, 2)), axis=0)
        lo = int(rng.integers(0, 10))  # the path is a window rows[lo : lo + n] of a longer array
        args = (float(rng.uniform(0.5, 30.0)), math.cos(k), math.sin(k), float(rng.normal()), float(rng.normal()),
                int(rng.integers(0, n + 2)) if k % 3 else 0)
        got = _target(rows, lo, lo + n, *args)
        assert got == pytest.approx(_target.py(rows, lo, lo + n, *args), abs=1e-12)
        assert got == pytest.approx(_target(rows[lo : lo + n].copy(), 0, n, *args), abs=1e-12)


def test_pure_pursuit_angle_matches_the_circle_through_the_target():
    # a circle of radius R through the origin tangent to x: the target at chord ld
    radius, ld, wheelbase = 20.0, 12.0, 2.7
    alpha = math.asin(ld / (2 * radius))
    tx, ty = ld * math.cos(alpha), ld * math.sin(alpha)
    assert pure_pursuit_angle(tx, ty, wheelbase) == pytest.approx(math.atan(wheelbase / radius))
    assert pure_pursuit_angle(10.0, 0.0, wheelbase) == 0.0
    with pytest.raises(PathError, match="rear axle"):
        pure_pursuit_angle(0.0, 0.0, wheelbase)


@pytest.mark.parametrize(("path", "match"), [
    (np.zeros((1, 2)), "at least two points"),
    (np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]), "repeated"),
    (np.array([[0.0, 0.0], [np.nan, 1.0]]), "NaN"),
    (np.zeros((3, 3)), "shape"),
])
def test_degenerate_paths_are_refused(path, match):
    with pytest.raises(PathError, match=match):
        check_path(path)


def test_world_to_vehicle_and_the_papers_pixel_transform():
    pts = np.array([[10.0, 20.0], [10.0, 25.0]])
    v = world_to_vehicle(pts, 10.0, 20.0, math.pi / 2)  # heading north
    assert v == pytest.approx(np.array([[0.0, 0.0], [5.0, 0.0]]))
    px = paper_pixel_transform(np.array([[13.0, 20.0]]), 10.0, 20.0, 90.0)  # 3 m to the right (east)
    assert px[0] == pytest.approx([180.0, 300.0])  # 10 px/m right of column 150, at the bottom row
    ahead = paper_pixel_transform(np.array([[10.0, 27.0]]), 10.0, 20.0, 90.0)
    assert ahead[0] == pytest.approx([150.0, 230.0])


def test_pid_filter_follows_without_steady_lag_and_clamps_its_integral():
    f = PidFilter(kp=3.0, ki=0.01, kd=0.03, dt=0.05, i_clamp=0.07)
    out = [f(0.1) for _ in range(200)]
    assert out[-1] == pytest.approx(0.1, abs=1e-3)
    assert abs(f.integral) <= 0.07
    f.reset(0.05)
    assert f.out == 0.05 and f.integral == 0.0
    assert f(0.05) == pytest.approx(0.05)  # bumpless: no jump from where it starts


def test_rate_compensation_of_algorithm_2():
    assert rate_compensate(0.5, 0.0, 0.02) == pytest.approx(0.02)
    assert rate_compensate(-0.5, 0.1, 0.02) == pytest.approx(0.08)
    assert rate_compensate(0.11, 0.1, 0.02) == pytest.approx(0.11)


def test_even_and_uneven_splines_agree_with_scipy_and_give_the_yaw():
    from scipy.interpolate import CubicSpline

    s = np.arange(30.0)
    pts = np.column_stack([20 * np.sin(s / 20), 20 * (1 - np.cos(s / 20))])  # arc of R 20, 1 m chords
    samples, yaw = resample(pts, 0.1)
    chord = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    ref = CubicSpline(np.arange(30.0), pts, bc_type="natural")(np.linspace(0, 29, len(samples)))
    assert np.abs(samples - ref).max() < 1e-9
    assert len(samples) == 291
    assert yaw[150] == pytest.approx(chord[15] / 20, abs=2e-3)  # tangent of the arc
    uneven = pts[[0, 1, 3, 4, 7, 9, 12, 15, 20, 29]]
    s2, y2 = resample(uneven, 0.1)
    assert np.hypot(*np.diff(s2, axis=0).T).max() < 0.11


@pytest.mark.parametrize("radius", [14.0, -50.0, 300.0, 1e6])
def test_nearest_sample_is_the_brute_force_nearest_of_the_resampling(radius):
    from hybridtrack.trackers.spline import nearest_sample

    rng = np.random.default_rng(1)
    s = np.arange(30.0)
    pts = np.column_stack([radius * np.sin(s / radius), radius * (1 - np.cos(s / radius))]) + [350e3, 4e6]
    samples, yaw = resample(pts, 0.1)
    for _ in range(200):
        q = pts[rng.integers(0, 30)] + rng.normal(0.0, 1.5, 2)
        i = int(np.argmin(((samples - q) ** 2).sum(axis=1)))
        x, y, a = nearest_sample(pts, q[0], q[1], 0.1)
        assert (x, y) == pytest.approx(tuple(samples[i]), abs=1e-6)  # UTM-sized coordinates
        assert a == pytest.approx(float(yaw[i]), abs=1e-7)

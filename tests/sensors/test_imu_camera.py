import math

import numpy as np
import pytest

from hybridtrack.maps.scenario import load_scenario
from hybridtrack.sensors.camera import CameraFaults, CameraModel
from hybridtrack.sensors.imu import ImuConfig, SimulatedImu
from hybridtrack.sensors.oracle import OracleSegmenter
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020

CAM = CameraModel.from_vehicle(IONIQ_ELECTRIC_2020)


def test_imu_noise_and_drift_are_small_and_seeded():
    a = SimulatedImu(ImuConfig(), np.random.default_rng(4))
    b = SimulatedImu(ImuConfig(), np.random.default_rng(4))
    errs = []
    for k in range(6000):
        sa, sb = a.measure(k / 100, 1.0, 0.0), b.measure(k / 100, 1.0, 0.0)
        assert sa == sb
        errs.append(sa.yaw - 1.0)
    errs = np.array(errs)
    assert np.abs(errs).max() < math.radians(2.0)
    assert np.std(np.diff(errs)) == pytest.approx(math.sqrt(2) * math.radians(0.05), rel=0.2)


@pytest.mark.parametrize("field, value", [("sigma_dynamic", -0.001), ("rate_sigma", math.nan), ("rate_hz", 0.0),
                                          ("bias_walk", math.inf)])
def test_an_imu_config_with_a_negative_or_non_finite_figure_is_refused(field, value):
    with pytest.raises(ValueError, match=f"IMU {field} must be finite"):
        ImuConfig(**{field: value})


def test_camera_intrinsics_from_the_field_of_view():
    assert CAM.fx == pytest.approx(820.0)
    assert (CAM.width, CAM.height) == (1640, 590)
    assert CAM.x == pytest.approx(1.47)


def test_ground_image_ground_round_trip():
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(6, 60, 200), rng.uniform(-8, 8, 200)])
    uv = CAM.ground_to_image(pts)
    assert np.allclose(CAM.image_to_ground(uv), pts, atol=1e-9)
    h = CAM.ground_homography()
    hom = np.column_stack([pts, np.ones(len(pts))]) @ h.T
    assert np.allclose(hom[:, :2] / hom[:, 2:], uv)
    assert np.isnan(CAM.ground_to_image(np.array([[0.0, 0.0]]))).all()  # behind the camera
    assert np.isnan(CAM.image_to_ground(np.array([[820.0, 10.0]]))).all()  # above the horizon


def test_oracle_draws_the_lane_lines_where_the_map_puts_them():
    sc = load_scenario("straight")
    hd = sc.hdmap
    seg = OracleSegmenter(CAM, hd)
    i = hd.index(50.0)
    r = hd.route
    frame = seg.render(0.0, r.x[i], r.y[i], r.yaw[i], 50.0, 0.0)
    labels = frame.labels
    assert labels.shape == (590, 1640) and labels.dtype == np.uint8
    assert set(np.unique(labels)) <= {0, 1, 2, 3}  # centre line (2), curb (3), far curb (1)
    # at 10 m ahead of the camera the left line (centre, +1.75 m) and right line (curb, -1.75 m)
    for label, lateral in ((2, 1.75), (3, -1.75)):
        u, v = CAM.ground_to_image(np.array([[CAM.x + 10.0, lateral]]))[0]
        row = labels[int(round(v))]
        cols = np.flatnonzero(row == label)
        assert cols.size and abs(cols.mean() - u) < 3.0


def test_oracle_leaves_out_absent_markings_and_applies_seeded_faults():
    hd = load_scenario("junctions").hdmap
    seg = OracleSegmenter(CAM, hd)
    i = hd.index(50.0)  # the right edge line is absent from 55 to 80 m
    r = hd.route
    frame = seg.render(0.0, r.x[i], r.y[i], r.yaw[i], 50.0, 0.0)
    u, v = CAM.ground_to_image(np.array([[CAM.x + 15.0, -1.75]]))[0]  # 66.5 m: in the mouth
    assert not (frame.labels[int(v) - 2 : int(v) + 3, int(u) - 15 : int(u) + 15] == 3).any()
    faults = CameraFaults(dropout=0.5, occlusion=0.5, false_blob=0.5)
    a = OracleSegmenter(CAM, hd, faults, np.random.default_rng(9))
    b = OracleSegmenter(CAM, hd, faults, np.random.default_rng(9))
    dropped = 0
    for k in range(20):
        fa = a.render(k, r.x[i], r.y[i], r.yaw[i], 50.0, 0.0)
        fb = b.render(k, r.x[i], r.y[i], r.yaw[i], 50.0, 0.0)
        dropped += fa.labels is None
        assert (fa.labels is None and fb.labels is None) or np.array_equal(fa.labels, fb.labels)
    assert 3 <= dropped <= 17
    with pytest.raises(ValueError, match="seeded"):
        OracleSegmenter(CAM, hd, faults)


def test_the_compiled_line_outlines_equal_their_python_and_the_polygons_keep_their_order():
    from hybridtrack.sensors.oracle import _polygon_vertices, _strip_outline

    rng = np.random.default_rng(7)
    for _ in range(50):
        n = 400
        vx = np.cumsum(rng.uniform(0.05, 0.15, n))
        vy = np.cumsum(rng.normal(0.0, 0.01, n))
        paint = rng.random(n) < 0.7
        a = _strip_outline(vx, vy, paint, 5, 0.15, 5.0, 1.47, 820.0)
        b = _strip_outline.py(vx, vy, paint, 5, 0.15, 5.0, 1.47, 820.0)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
        uv = np.where(rng.random(a[0].shape) < 0.01, np.nan, a[0] * 37.0)
        verts, keep = _polygon_vertices(uv, a[1])
        m, start = len(uv) // 2, 0
        for k, ok in zip(a[1], keep, strict=True):  # left outline forward, right outline back, rounded
            poly = np.vstack([uv[start : start + k], uv[m + start : m + start + k][::-1]])
            assert ok == bool(np.isfinite(poly).all())
            if ok:
                assert np.array_equal(verts[2 * start : 2 * start + 2 * k], np.round(poly).astype(np.int32))
            start += k

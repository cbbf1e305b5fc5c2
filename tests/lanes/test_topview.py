import numpy as np
import pytest

from hybridtrack.lanes import LaneProcessor, TopView
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.sensors.camera import CameraModel
from hybridtrack.sensors.oracle import OracleSegmenter
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020

CAM = CameraModel.from_vehicle(IONIQ_ELECTRIC_2020)
TV = TopView()


def test_pixels_and_metres_round_trip_and_vehicle_at_bottom_centre():
    assert TV.to_pixels(np.array([[0.0, 0.0]]))[0] == pytest.approx([150.0, 299.0])
    assert TV.to_metres(np.array([[150.0, 0.0]]))[0] == pytest.approx([29.9, 0.0])
    assert TV.to_metres(np.array([[0.0, 299.0]]))[0] == pytest.approx([0.0, 6.0])  # left edge: +6 m
    xy = np.random.default_rng(0).uniform([0, -6], [30, 6], (50, 2))
    assert np.allclose(TV.to_metres(TV.to_pixels(xy)), xy)


def _apply(h, pts):
    p = np.column_stack([pts, np.ones(len(pts))]) @ h.T
    return p[:, :2] / p[:, 2:]


def test_camera_homography_maps_image_of_a_ground_point_to_its_top_view_pixel():
    h = TV.from_camera(CAM)
    ground = np.column_stack([np.linspace(6, 29, 20), np.linspace(-5, 5, 20)])
    assert np.allclose(_apply(h, CAM.ground_to_image(ground)), TV.to_pixels(ground), atol=1e-6)


def test_four_point_form_gives_the_same_homography():
    ground = np.array([[8.0, 2.0], [8.0, -2.0], [25.0, 3.0], [25.0, -3.0]])
    h4 = TopView.from_points(CAM.ground_to_image(ground), TV.to_pixels(ground))
    h = TV.from_camera(CAM)
    assert np.allclose(h4 / h4[2, 2], h / h[2, 2], rtol=1e-4, atol=1e-6)
    proc = LaneProcessor(CAM, homography=h4)
    assert proc.visible_rows == TV.size  # no camera model: the whole top view is warped


def ego_lane_widths_px(camera: CameraModel, rows: range) -> np.ndarray:
    """[px] the distance between the two ego lines (labels 2 and 3) on the top view's ``rows``, where
    both show, of the oracle's labels of the straight at s = 60 m seen through ``camera``."""
    hd = load_scenario("straight").hdmap
    r, i = hd.route, hd.index(60.0)
    labels = OracleSegmenter(camera, hd).render(0.0, r.x[i], r.y[i], r.yaw[i], 60.0, 0.0).labels
    top = LaneProcessor(camera).warp(labels)
    widths = []
    for v in rows:
        left, right = np.flatnonzero(top[v] == 2), np.flatnonzero(top[v] == 3)
        if left.size and right.size:
            widths.append(right.mean() - left.mean())
    return np.array(widths)


def test_straight_lane_is_parallel_and_at_its_width_in_the_top_view():
    widths = ego_lane_widths_px(CAM, range(20, 240, 10))
    assert len(widths) > 15
    assert np.allclose(widths * TV.sy, 3.5, atol=0.08)  # 3.5 m lane at 0.04 m/px
    assert np.ptp(widths) * TV.sy < 0.12  # parallel, not converging to a vanishing point


def test_warp_equals_opencvs_full_perspective_warp():
    import cv2

    hd = load_scenario("steep_curve").hdmap
    seg = OracleSegmenter(CAM, hd)
    proc = LaneProcessor(CAM)
    r = hd.route
    for s in (20.0, 60.0, 90.0):
        i = hd.index(s)
        labels = seg.render(0.0, r.x[i], r.y[i], r.yaw[i], s, 0.0).labels
        full = cv2.warpPerspective(labels, proc.homography, (300, 300), flags=cv2.INTER_NEAREST)
        ours = proc.warp(labels)
        # the same nearest pixels but for the rounding of exact half pixels
        assert np.count_nonzero(ours != full) <= 1e-3 * np.count_nonzero(full)
        eroded = cv2.erode(full, np.ones((3, 3), np.uint8))
        assert np.count_nonzero(proc.erode(ours) != eroded) <= 2e-3 * np.count_nonzero(full)

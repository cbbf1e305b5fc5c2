"""The lane pipeline, the renderers and ENet-SAD follow the vehicle's camera (its intrinsics, image
size, mount and pitch), and comma2k19's one real frame through ``lanes process --enet``."""

import json
import math

import numpy as np
import pytest

from hybridtrack.lanes import LaneProcessor, TopView
from hybridtrack.lanes.horizon import HorizonError, vanishing_point
from hybridtrack.lanes.pipeline import LaneImageError
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.perception.segmenter import (
    INPUT_HEIGHT,
    INPUT_WIDTH,
    TRAINING_HORIZON,
    EnetSegmenter,
    SegmentationInputError,
    input_window,
    network_camera,
)
from hybridtrack.sensors.camera import CameraFaults, CameraModel
from hybridtrack.sensors.oracle import OracleSegmenter
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020
from hybridtrack.vehicle.files import load_vehicle
from tests.lanes.test_topview import ego_lane_widths_px

RAV4 = load_vehicle("toyota-rav4-2017")
CAM = CameraModel.from_vehicle(RAV4)
IONIQ = CameraModel.from_vehicle(IONIQ_ELECTRIC_2020)
SEGMENT = "comma2k19/Example_1/b0c9d2329ad1606b|2018-08-02--08-34-47/40"


def test_the_network_sees_the_whole_ioniq_image_and_a_band_of_a_taller_one():
    assert input_window(IONIQ) == (0, 0, 1640, 590)
    assert network_camera(IONIQ) == IONIQ.resized(INPUT_WIDTH, INPUT_HEIGHT)  # a fifth, as the network was trained
    u0, v0, w, h = input_window(CAM)
    assert (u0, w, h) == (0, 1164, 419)  # 1164 x 118 / 328 rows: the network's aspect, no squeezing
    assert abs((CAM.horizon_v - v0) / h - TRAINING_HORIZON) < 1.0 / h  # the horizon where training had it
    assert 0.44 < TRAINING_HORIZON < 0.46


def test_a_cropped_and_resized_camera_images_a_ground_point_where_the_scaled_pixel_is():
    u0, v0, w, h = input_window(CAM)
    net = network_camera(CAM)
    ground = np.column_stack([np.linspace(6.0, 40.0, 9), np.linspace(-3.0, 3.0, 9)])
    uv, uv_net = CAM.ground_to_image(ground), net.ground_to_image(ground)
    scale = np.array([INPUT_WIDTH / w, INPUT_HEIGHT / h])
    assert np.allclose((uv - [u0, v0] + 0.5) * scale - 0.5, uv_net, atol=1e-9)  # pixel centres at whole numbers


def test_the_oracle_and_the_top_view_follow_the_rav4_camera():
    hd = load_scenario("straight").hdmap
    r, i = hd.route, hd.index(60.0)
    labels = OracleSegmenter(CAM, hd).render(0.0, r.x[i], r.y[i], r.yaw[i], 60.0, 0.0).labels
    assert labels.shape == (874, 1164)
    widths = ego_lane_widths_px(CAM, range(20, 230, 10))
    assert len(widths) > 15
    assert np.allclose(widths * TopView().sy, 3.5, atol=0.08)  # the 3.5 m lane, parallel
    with pytest.raises(LaneImageError, match=r"must be 1640 x 590 \(W x H, the camera's\), got 1164 x 874"):
        LaneProcessor(IONIQ).process(labels)
    res = LaneProcessor(CAM).process(labels)
    assert res.source == "both" and abs(res.offset_at_vehicle) < 0.05


def test_the_simulators_rgb_camera_renders_what_the_network_sees_of_the_vehicles_camera():
    from hybridtrack.perception.render import RgbCamera

    hd = load_scenario("straight").hdmap
    cam = RgbCamera(hd, CameraFaults.none(), np.random.default_rng(0), RAV4)
    assert cam.camera == network_camera(CAM)
    r, i = hd.route, hd.index(60.0)
    frame = cam.render(0.0, r.x[i], r.y[i], r.yaw[i], 60.0, 0.0)
    assert frame.image.shape == (INPUT_HEIGHT, INPUT_WIDTH, 3) and frame.lines_visible >= 2


def test_the_segmenter_maps_its_labels_back_into_the_camera_image_and_refuses_another_size():
    seg = EnetSegmenter()
    image = np.full((874, 1164, 3), 90, np.uint8)
    labels = seg.lane_labels(image, CAM)
    u0, v0, w, h = input_window(CAM)
    assert labels.shape == (874, 1164)
    assert not labels[:v0].any() and not labels[v0 + h:].any()  # nothing outside the window
    with pytest.raises(SegmentationInputError, match="1164 x 874 px is neither the camera's 1640 x 590"):
        seg.lane_labels(image)  # the default camera is the Ioniq's


def test_the_vanishing_point_needs_two_lines():
    with pytest.raises(HorizonError, match="0 lane line"):
        vanishing_point(np.zeros((874, 1164, 3), np.uint8), np.zeros((874, 1164), np.uint8), CAM)


def _ego_lines(lanes: list[dict]) -> tuple[float, float, float]:
    """(angle of the left line, of the right line [deg], mean width [m]) over the span both cover."""
    left, right = (next(ln for ln in lanes if ln["label"] == k) for k in (2, 3))
    assert left["present"] and right["present"], (left["reason"], right["reason"])
    x0, x1 = max(left["span_m"][0], right["span_m"][0]), min(left["span_m"][1], right["span_m"][1])
    assert x1 - x0 > 10.0

    def y(lane, x):
        return sum(c * x**k for k, c in enumerate(lane["coefficients"]))

    xs = np.linspace(x0, x1, 50)
    angle = [math.degrees(math.atan2(y(ln, x1) - y(ln, x0), x1 - x0)) for ln in (left, right)]
    return angle[0], angle[1], float(np.mean(y(left, xs) - y(right, xs)))


def test_comma2k19s_frame_through_lanes_process_enet_with_the_rav4(shared_data, tmp_path):
    from typer.testing import CliRunner

    from hybridtrack.cli.main import app

    image = shared_data / SEGMENT / "preview.png"
    out = tmp_path / "lanes.json"
    run = CliRunner().invoke(app, ["lanes", "process", str(image), "--enet", "--vehicle", "toyota-rav4-2017",
                                   "--json", str(out)])
    assert run.exit_code == 0, run.output
    left, right, width = _ego_lines(json.loads(out.read_text())["lanes"])
    assert abs(left - right) < 2.0  # parallel in the top view
    assert 3.3 <= width <= 4.0  # a US lane is about 3.7 m (11-12 ft)


def test_the_rav4s_pitch_is_where_the_frames_painted_lines_meet(shared_data):
    from hybridtrack.perception.culane import read_image

    image = read_image(shared_data / SEGMENT / "preview.png")
    labels = EnetSegmenter().lane_labels(image, CAM)
    hz = vanishing_point(image, labels, CAM)
    assert len(hz.lines) == 3 and max(abs(r) for r in hz.residuals) < 1.0  # three lines through one point
    assert math.degrees(hz.pitch) == pytest.approx(math.degrees(RAV4.camera.pitch), abs=0.1)
    assert 0.0 < math.degrees(hz.yaw) < 1.0  # the README's "mounting yaw of under a degree"
    # the Ioniq's camera on the same labels (scaled to its 1640 x 590) sees a lane nearly three times too wide
    import cv2

    res = LaneProcessor(IONIQ).process(cv2.resize(labels, (1640, 590), interpolation=cv2.INTER_NEAREST))
    assert _ego_lines([ln.as_dict() for ln in res.lanes])[2] > 6.0


def test_a_label_frame_of_another_camera_is_refused_by_the_frame_pipeline():
    from hybridtrack.sensors.camera import LaneFrame
    from hybridtrack.sim.perception import make_frame_pipeline

    run = make_frame_pipeline(RAV4)
    with pytest.raises(LaneImageError, match="a label image of 1640 x 590 px, but the camera of toyota-rav4-2017 "
                                             "takes 1164 x 874"):
        run(LaneFrame(stamp=0.0, labels=np.zeros((590, 1640), np.uint8), lines_visible=0))
    assert run(LaneFrame(stamp=0.0, labels=np.zeros((874, 1164), np.uint8), lines_visible=0)).path is None

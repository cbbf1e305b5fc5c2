import math

import numpy as np
import pytest

from hybridtrack.lanes import LaneProcessor
from hybridtrack.lanes.io import read_label_png, write_label_png
from hybridtrack.lanes.pipeline import LaneImageError, paper_lane_reliability_px, validate_labels
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.sensors.camera import CameraFaults, CameraModel
from hybridtrack.sensors.oracle import OracleSegmenter
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020

CAM = CameraModel.from_vehicle(IONIQ_ELECTRIC_2020)


def synthetic_top(curves: dict[int, callable], x_lo=6.0, x_hi=29.0, width_px=2) -> np.ndarray:
    """A top view with lane pixels drawn at y = f(x) for each label."""
    proc = LaneProcessor(CAM)
    tv = proc.topview
    top = np.zeros((tv.size, tv.size), np.uint8)
    for lab, f in curves.items():
        for v in range(tv.size):
            x = tv.x0 + (tv.v0 - v) * tv.sx
            if x_lo <= x <= x_hi:
                u = int(round(tv.u0 - f(x) / tv.sy))
                top[v, max(u, 0): u + width_px] = lab
    return top


def fit_top(top):
    proc = LaneProcessor(CAM)
    return proc.fit(*proc.extract(top)), proc


def test_a_sampled_cubic_fits_back_and_is_chosen():
    def f(x):
        return 1.6 - 0.02 * x + 0.004 * x**2 - 0.0002 * x**3

    lanes, _ = fit_top(synthetic_top({2: f}, width_px=1))
    left = lanes[1]
    assert left.present and left.degree == 3
    xs = np.linspace(6, 29, 50)
    assert np.max(np.abs(left.y_at(xs) - f(xs))) < 0.03  # within a pixel (0.04 m)
    assert left.variances[2] < left.variances[0]


def test_a_straight_line_chooses_the_linear_fit_on_held_out_pixels():
    lanes, _ = fit_top(synthetic_top({3: lambda x: -1.75 + 0.01 * x}, width_px=1))
    right = lanes[2]
    assert right.degree == 1
    assert right.coefficients[0] == pytest.approx(-1.75, abs=0.03)
    assert right.coefficients[1] == pytest.approx(0.01, abs=0.002)


def test_all_four_lanes_are_fitted_together():
    curves = {1: lambda x: 5.0, 2: lambda x: 1.75, 3: lambda x: -1.75, 4: lambda x: -5.0 + 0.001 * x * x}
    lanes, _ = fit_top(synthetic_top(curves))
    assert [lane.present for lane in lanes] == [True] * 4
    assert lanes[3].degree == 2


def test_absent_lanes_say_why():
    top = synthetic_top({2: lambda x: 1.75}, x_lo=6.0, x_hi=8.0)  # visible over 2 m only
    lanes, _ = fit_top(top)
    assert not lanes[1].present and "visible over" in lanes[1].reason
    assert not lanes[2].present and "0 pixels" in lanes[2].reason


def test_a_lane_on_too_few_rows_is_fitted_by_a_line_or_refused():
    proc = LaneProcessor(CAM)
    tv, hold = proc.topview, proc.config.holdout
    rows = [v for v in range(proc.visible_rows) if v % hold][:: 40][:3]  # three fit rows, metres apart
    top = np.zeros((tv.size, tv.size), np.uint8)
    for v in rows[:2]:
        top[v, 140:170] = 2  # two rows: a line, not a curve (their normal equations are singular)
    for v in rows:
        top[v, 100:130] = 3
    top[rows[0], 180:200] = 4
    top[rows[2] - rows[2] % hold, 180:200] = 4  # one fit row and one held-out row, metres apart
    lanes = proc.fit(*proc.extract(top))
    assert lanes[1].present and lanes[1].degree == 1 and math.isinf(lanes[1].variances[1])
    assert lanes[2].present and lanes[2].degree <= 2
    assert not lanes[3].present and "fit row" in lanes[3].reason
    assert all(np.isfinite(lane.coefficients).all() for lane in lanes if lane.present)


def test_short_lanes_cannot_take_a_cubic():
    lanes, _ = fit_top(synthetic_top({2: lambda x: 1.0 + 0.01 * x**2}, x_lo=6.0, x_hi=13.0))
    assert lanes[1].present and lanes[1].degree <= 2


def test_vision_path_from_both_one_or_no_lane():
    both = synthetic_top({2: lambda x: 1.75, 3: lambda x: -1.75})
    lanes, proc = fit_top(both)
    path, source, poly = proc.path(lanes)
    assert source == "both" and path.shape == (31, 2)
    assert path[0, 0] == pytest.approx(0.0) and np.allclose(path[:, 1], 0.0, atol=0.03)
    lanes, proc = fit_top(synthetic_top({3: lambda x: -1.75}))
    path, source, _ = proc.path(lanes)
    assert source == "right" and np.allclose(path[:, 1], 0.0, atol=0.03)  # right lane + half of 3.5 m
    lanes, proc = fit_top(np.zeros((300, 300), np.uint8))
    assert proc.path(lanes) == (None, "none", None)


def _oracle_errors(name, mask=None, step=3.0):
    """Vision-path lateral errors [m] against the true lane centre, 0-20 m ahead, over a route."""
    hd = load_scenario(name).hdmap
    seg = OracleSegmenter(CAM, hd)
    proc = LaneProcessor(CAM)
    r = hd.route
    errs = []
    xs = np.linspace(0.0, 20.0, 21)
    for s in np.arange(5.0, hd.length - 35.0, step):
        i = hd.index(s)
        labels = seg.render(0.0, r.x[i], r.y[i], r.yaw[i], s, 0.0).labels
        if mask is not None:
            labels = np.where(labels == mask, 0, labels).astype(np.uint8)
        res = proc.process(labels)
        assert res.path is not None, f"{name} at {s:.0f} m: no vision path"
        j = hd.index(s + 40.0)
        dx, dy = r.x[i:j] - r.x[i], r.y[i:j] - r.y[i]
        c, sn = math.cos(r.yaw[i]), math.sin(r.yaw[i])
        vx, vy = c * dx + sn * dy, -sn * dx + c * dy
        truth = np.interp(xs, vx, vy)
        errs.append(np.interp(xs, res.path[:, 0], res.path[:, 1]) - truth)
    return np.concatenate(errs)


@pytest.mark.parametrize("name", ["straight", "slight_curve", "steep_curve"])
def test_vision_path_accuracy_on_clean_oracle_frames(name):
    e = _oracle_errors(name)
    assert np.sqrt(np.mean(e**2)) <= 0.10


@pytest.mark.parametrize("name", ["straight", "slight_curve", "steep_curve"])
@pytest.mark.parametrize("masked", [2, 3])
def test_vision_path_accuracy_with_one_lane_masked(name, masked):
    e = _oracle_errors(name, mask=masked)
    assert np.sqrt(np.mean(e**2)) <= 0.25


def test_lane_reliability_follows_the_offset_at_the_vehicle():
    hd = load_scenario("straight").hdmap
    seg = OracleSegmenter(CAM, hd)
    proc = LaneProcessor(CAM)
    r, i = hd.route, hd.index(50.0)
    for lateral, reliable in ((0.0, 1), (0.5, 1), (-0.6, 1), (0.9, 0), (-1.0, 0)):
        x, y = r.x[i] - lateral * math.sin(r.yaw[i]), r.y[i] + lateral * math.cos(r.yaw[i])
        res = proc.process(seg.render(0.0, x, y, r.yaw[i], 50.0, lateral).labels)
        assert res.offset_at_vehicle == pytest.approx(-lateral, abs=0.05)
        assert res.lane_reliability == reliable  # |offset| < 3.5 m / 5 = 0.7 m
    assert paper_lane_reliability_px(150 + 19, 100) and not paper_lane_reliability_px(150 + 21, 100)


def test_all_background_is_no_path_not_an_error():
    res = LaneProcessor(CAM).process(np.zeros((590, 1640), np.uint8))
    assert res.path is None and res.lane_reliability == 0 and res.source == "none"
    assert all(not lane.present for lane in res.lanes)


@pytest.mark.parametrize(
    ("img", "match"),
    [
        (np.zeros((590, 1640, 3), np.uint8), "2-D"),
        (np.zeros((480, 640), np.uint8), "1640 x 590"),
        (np.full((590, 1640), 5, np.uint8), "found 5..5"),
        (np.full((590, 1640), np.nan), "NaN"),
        (np.full((590, 1640), 1.5), "whole numbers"),
        (np.full((590, 1640), -1, np.int16), "found -1..-1"),
        (np.zeros((590, 1640), np.complex64), "integer dtype"),
    ],
)
def test_bad_label_images_are_refused(img, match):
    with pytest.raises(LaneImageError, match=match):
        LaneProcessor(CAM).process(img)


def test_float_labels_with_whole_numbers_are_accepted():
    assert validate_labels(np.zeros((590, 1640), np.float32)).dtype == np.uint8


def test_label_png_round_trip_and_file_errors(tmp_path):
    hd = load_scenario("slight_curve").hdmap
    r, i = hd.route, hd.index(80.0)
    labels = OracleSegmenter(CAM, hd).render(0.0, r.x[i], r.y[i], r.yaw[i], 80.0, 0.0).labels
    path = write_label_png(tmp_path / "frame.png", labels)
    assert np.array_equal(read_label_png(path), labels)
    with pytest.raises(LaneImageError, match="no such file"):
        read_label_png(tmp_path / "missing.png")
    (tmp_path / "junk.png").write_text("not an image")
    with pytest.raises(LaneImageError, match="not a readable image"):
        read_label_png(tmp_path / "junk.png")
    import cv2

    rgb = np.zeros((590, 1640, 3), np.uint8)
    rgb[..., 2] = 1
    cv2.imwrite(str(tmp_path / "rgb.png"), rgb)
    with pytest.raises(LaneImageError, match="one channel"):
        read_label_png(tmp_path / "rgb.png")


def test_faulty_frames_still_give_finite_results():
    hd = load_scenario("roundabout").hdmap
    seg = OracleSegmenter(CAM, hd, CameraFaults(dropout=0.0, occlusion=0.5, false_blob=0.5), np.random.default_rng(0))
    proc = LaneProcessor(CAM)
    r = hd.route
    for s in np.arange(5.0, 130.0, 5.0):
        i = hd.index(s)
        res = proc.process(seg.render(0.0, r.x[i], r.y[i], r.yaw[i], s, 0.0).labels)
        if res.path is not None:
            assert np.isfinite(res.path).all()
        assert res.lane_reliability in (0, 1)


def test_the_simulator_runs_every_camera_frame_through_the_pipeline():
    from hybridtrack.sim import SimConfig, simulate

    r = simulate("junctions", "reference", seed=0, config=SimConfig(camera="on"))
    lanes = r.lanes
    assert lanes is not None and len(lanes.t) > 600
    expected = len(r.t) / 3  # one frame every 3 ticks, minus the dropped ones
    assert len(lanes.t) + lanes.dropped == pytest.approx(expected, abs=3)
    assert lanes.path.shape == (len(lanes.t), 31, 2)
    assert lanes.reliability.mean() > 0.9
    # in the junction mouths one line is missing: the path comes from the other lane there
    assert "left" in lanes.source or "right" in lanes.source
    s_at = np.interp(lanes.stamp, r.t, r.s)
    one_lane = np.array([src in ("left", "right") for src in lanes.source])
    assert one_lane.any() and np.all((s_at[one_lane] > 30) & (s_at[one_lane] < 245))
    assert simulate("straight", "reference", seed=0).lanes is None  # camera off when nobody reads it

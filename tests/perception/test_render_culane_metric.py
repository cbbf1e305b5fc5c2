import math

import numpy as np
import pytest

from hybridtrack.maps.scenario import load_scenario
from hybridtrack.perception.culane import CulaneDataset, CulaneError, CulaneWriter, read_image, read_lines
from hybridtrack.perception.dataset import random_scenario, render_frames, scaled_camera
from hybridtrack.perception.metric import F1Counter, lanes_from_labels, match_lanes
from hybridtrack.perception.render import Look, RoadRenderer

CAM = scaled_camera(328, 118)


def _frame(name="straight", s=40.0, lateral=0.0, look=None):
    sc = load_scenario(name)
    m = sc.hdmap
    r, i = m.route, m.index(s)
    x, y = r.x[i] - lateral * math.sin(r.yaw[i]), r.y[i] + lateral * math.cos(r.yaw[i])
    rr = RoadRenderer(CAM, m)
    return sc, rr, rr.render(x, y, float(r.yaw[i]), s, lateral, look or Look.plain(), np.random.default_rng(0))


@pytest.mark.parametrize("lateral", [0.0, 0.6])
def test_rendered_lanes_lie_where_the_map_puts_them(lateral):
    sc, rr, f = _frame(lateral=lateral)
    offsets = sorted({b.offset for b in sc.hdmap.boundaries}, reverse=True)  # left to right
    present = [k for k, lane in enumerate(f.lanes) if lane is not None]
    assert present == [0, 1, 2]  # opposing edge, centre line, right edge of a two-lane road
    for k, off in zip(present, offsets, strict=True):
        ground = CAM.image_to_ground(f.lanes[k])
        ok = np.isfinite(ground).all(axis=1)
        assert ok.sum() > 5
        # on the straight the lateral position of a line in the vehicle frame is its offset minus ours
        assert np.abs(ground[ok, 1] - (off - lateral)).max() < 0.08
        # and the label image carries that lane's value under its points
        u, v = np.round(f.lanes[k][:, 0]).astype(int), np.round(f.lanes[k][:, 1]).astype(int)
        assert (f.labels[v, u] == k + 1).mean() > 0.9
    assert f.image.shape == (118, 328, 3) and f.image.dtype == np.uint8


def test_markings_absent_in_the_map_are_absent_in_the_labels_and_the_image():
    sc, rr, f = _frame("junctions", s=40.0)  # the right edge is unpainted from 55 to 80 m
    assert f.lanes[1] is not None and f.lanes[2] is not None
    right, centre = CAM.image_to_ground(f.lanes[2]), CAM.image_to_ground(f.lanes[1])
    assert np.nanmax(right[:, 0]) < 16.0  # the right lane ends at the junction mouth, 15 m ahead
    assert np.nanmax(centre[:, 0]) > 40.0  # the centre line goes on


def test_random_roads_are_valid_scenarios_and_frames_are_reproducible():
    sc = random_scenario(np.random.default_rng(3))
    assert sc.hdmap.length > 200
    a = [f.image for _, f in render_frames(CAM, 3, 7)]
    b = [f.image for _, f in render_frames(CAM, 3, 7)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    tunnel = Look.random(np.random.default_rng(0), tunnel=True)
    assert tunnel.brightness < 0.7


def test_culane_round_trip_and_errors(tmp_path):
    w = CulaneWriter(tmp_path, "test")
    frames = list(render_frames(CAM, 2, 5, "builtin"))
    for k, (_, f) in enumerate(frames):
        w.add(f"f{k}", f.image, f.labels, f.lanes)
    w.close()
    ds = CulaneDataset(tmp_path, "test")
    assert len(ds) == 2
    _, f0 = frames[0]
    assert ds.items[0].present == tuple(int(lane is not None) for lane in f0.lanes)
    assert np.array_equal(ds.labels(0), f0.labels)
    lanes = ds.lanes(0)
    assert len(lanes) == sum(lane is not None for lane in f0.lanes)
    assert np.allclose(lanes[0], [lane for lane in f0.lanes if lane is not None][0], atol=1e-3)
    assert ds.image(0).shape == f0.image.shape

    with pytest.raises(CulaneError, match="no list file"):
        CulaneDataset(tmp_path, "train")
    with pytest.raises(CulaneError, match="no such folder"):
        CulaneDataset(tmp_path / "nowhere")
    (tmp_path / "list" / "bad_gt.txt").write_text("/a.jpg /b.png 1 1\n")
    with pytest.raises(CulaneError, match="line 1"):
        CulaneDataset(tmp_path, "bad")
    bad = tmp_path / "x.lines.txt"
    bad.write_text("1 2 3\n")
    with pytest.raises(CulaneError, match="x y pairs"):
        read_lines(bad)
    bad.write_text("1 2 three 4\n")
    with pytest.raises(CulaneError, match="not a list of numbers"):
        read_lines(bad)
    (tmp_path / "corrupt.jpg").write_bytes(b"not a jpeg")
    with pytest.raises(CulaneError, match="not a readable image"):
        read_image(tmp_path / "corrupt.jpg")
    import cv2

    cv2.imwrite(str(tmp_path / "grey.png"), np.zeros((10, 10), np.uint8))
    with pytest.raises(CulaneError, match="3 colour channels"):
        read_image(tmp_path / "grey.png")
    with pytest.raises(CulaneError, match="no such file"):
        read_image(tmp_path / "missing.jpg")


def _vertical_lanes():
    rows = np.arange(589.0, 250.0, -10.0)
    return [np.column_stack([np.full_like(rows, u), rows]) for u in (400.0, 800.0, 1200.0)]


def test_culane_metric_known_answers():
    gt = _vertical_lanes()
    c = F1Counter()
    c.add([g.copy() for g in gt], gt, 590, 1640)
    assert (c.tp, c.fp, c.fn) == (3, 0, 0) and c.f1 == 1.0
    shifted = F1Counter()
    shifted.add([g + [40.0, 0.0] for g in gt], gt, 590, 1640)
    assert shifted.tp == 0 and shifted.f1 == 0.0
    near = F1Counter()  # 10 px off: IoU 20/40 = 0.5 is not > 0.5; 5 px off: 25/35 passes
    near.add([g + [5.0, 0.0] for g in gt], gt, 590, 1640)
    assert near.tp == 3
    # one-to-one: two predictions on one lane give one TP and one FP
    assert match_lanes([gt[0], gt[0] + [1.0, 0.0]], [gt[0]], 590, 1640) == 1
    half = F1Counter()
    half.add(gt[:2], gt, 590, 1640)
    assert half.precision == 1.0 and half.recall == pytest.approx(2 / 3)


def test_lanes_from_labels_reads_the_label_image_back():
    _, _, f = _frame()
    lanes = lanes_from_labels(f.labels)
    c = F1Counter()
    c.add(lanes, [lane for lane in f.lanes if lane is not None], 118, 328)
    assert c.f1 == 1.0
    assert lanes_from_labels(f.labels, present=np.array([0.0, 0.9, 0.9, 0.0]))[0][0, 0] == pytest.approx(
        lanes[1][0, 0])

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from hybridtrack.perception.dataset import in_memory, scaled_camera  # noqa: E402
from hybridtrack.perception.enet import EnetSad  # noqa: E402
from hybridtrack.perception.segmenter import (  # noqa: E402
    EnetSegmenter,
    ModelError,
    SegmentationInputError,
    default_model_path,
    prepare,
)
from hybridtrack.perception.train import (  # noqa: E402
    TrainConfig,
    export_onnx,
    load_model,
    near_tie_indices,
    train,
)

torch.set_num_threads(1)


def test_enet_sad_shapes_any_size_and_attention():
    m = EnetSad().eval()
    with torch.no_grad():
        seg, exist, maps = m(torch.zeros(2, 3, 120, 328), attention=True)
        assert seg.shape == (2, 5, 120, 328) and exist.shape == (2, 4)
        assert len(maps) == 3 and all(a.shape == (2, 1, 15, 41) for a in maps)
        assert torch.allclose(maps[0].sum(dim=(1, 2, 3)), torch.ones(2))  # spatial softmax
        seg2, exist2 = m(torch.zeros(1, 3, 96, 256))  # the existence branch pools globally
        assert seg2.shape == (1, 5, 96, 256) and exist2.shape == (1, 4)
        with pytest.raises(ValueError, match="multiples of 8"):
            m(torch.zeros(1, 3, 118, 328))


@pytest.fixture(scope="module")
def data():
    return in_memory(scaled_camera(328, 118), 16, 11)


def test_a_fresh_model_exports_to_onnx_exactly(tmp_path):
    torch.manual_seed(0)
    assert export_onnx(EnetSad(), tmp_path / "m.onnx") < 1e-5


def test_a_trained_model_exports_to_onnx_exactly(tmp_path, data):
    cfg = TrainConfig(steps=20, batch=2, lr=5e-3, frames=16, seed=1, sad_start=14, checkpoint_every=10, threads=1)
    train(cfg, tmp_path / "a", data=data)
    assert export_onnx(load_model(tmp_path / "a" / "checkpoint.pt"), tmp_path / "m.onnx") < 1e-4


def test_a_max_pool_near_tie_is_taken_as_onnxruntime_breaks_it():
    # the window onnxruntime and PyTorch broke differently after 20 steps at seed 1 (1 ulp apart in
    # PyTorch, equal in onnxruntime), beside a window with a clear maximum
    inp = np.array([[[[2.5610945, 1.3342862, 3.0, 1.0],
                      [0.0329043, 2.5610948, 0.0, 2.0]]]], np.float32)
    _, mine = torch.nn.functional.max_pool2d(torch.from_numpy(inp), 2, 2, return_indices=True)
    mine = mine.numpy()
    assert mine.tolist() == [[[[5, 2]]]]
    new, taken = near_tie_indices(inp, mine, np.array([[[[0, 7]]]]))  # the tie broken the other way; 2.0 < 3.0
    assert new.tolist() == [[[[0, 2]]]] and taken == 1  # a real disagreement stays and shows in the outputs
    new, taken = near_tie_indices(inp, mine, np.array([[[[0, 99]]]]))  # outside the plane
    assert new.tolist() == [[[[0, 2]]]] and taken == 1


def test_short_training_lowers_the_loss_resumes_exactly_and_exports_to_onnx(tmp_path, data):
    cfg = TrainConfig(steps=20, batch=2, lr=5e-3, frames=16, seed=1, sad_start=14, checkpoint_every=10, threads=1)
    full = train(cfg, tmp_path / "a", data=data)["losses"]
    assert np.mean(full[-5:]) < 0.8 * np.mean(full[:5])

    class Stop(Exception):
        pass

    def stop_at_12(step, loss):
        if step == 12:
            raise Stop

    with pytest.raises(Stop):
        train(cfg, tmp_path / "b", data=data, on_step=stop_at_12)
    resumed = train(cfg, tmp_path / "b", resume=True, data=data)["losses"]
    assert len(resumed) == 20
    assert np.allclose(resumed, full, rtol=1e-4)  # the checkpoint at step 10, then the same steps

    export_onnx(load_model(tmp_path / "a" / "checkpoint.pt"), tmp_path / "m.onnx")
    seg = EnetSegmenter(tmp_path / "m.onnx")
    labels, prob = seg.segment(data[0][0])
    assert labels.shape == (118, 328) and prob.shape == (4,)


def test_segmenter_errors_name_the_file_and_problem(tmp_path):
    with pytest.raises(ModelError, match="no such file"):
        EnetSegmenter(tmp_path / "missing.onnx")
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"\x00garbage")
    with pytest.raises(ModelError, match="does not load"):
        EnetSegmenter(bad)
    with pytest.raises(SegmentationInputError, match=r"\(H, W, 3\)"):
        prepare(np.zeros((118, 328), np.uint8))
    with pytest.raises(SegmentationInputError, match="uint8"):
        prepare(np.zeros((118, 328, 3), np.float32))
    assert prepare(np.zeros((590, 1640, 3), np.uint8)).shape == (1, 3, 120, 328)  # resized


def test_the_shipped_model_finds_the_lanes_of_unseen_scenes():
    from hybridtrack.perception.evaluate import evaluate

    assert default_model_path().is_file(), "the trained model must ship in the package"
    out = evaluate(frames=40)
    assert out["f1"] > 0.85


def test_the_full_camera_to_steering_loop_drives_the_straight():
    from hybridtrack.metrics.metrics import summarize
    from hybridtrack.sim import simulate

    r = simulate("straight", "hybrid", 0, perception="enet")
    assert r.success, r.failure_reason
    rec = summarize(r)
    assert rec["perception"] == "enet" and rec["perception_ms_median"] > 0
    assert len(r.lanes.t) > 100 and np.mean(np.asarray(r.lanes.reliability)) > 0.9

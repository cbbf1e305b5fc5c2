"""Training ENet-SAD on synthetic frames (PyTorch), with checkpoints, resume and ONNX export.

Every random choice is seeded: the frames by ``seed``; the batch, the augmentation and dropout of
step k by (seed, k), so a run resumed from a checkpoint continues exactly as the uninterrupted run.
Loss: weighted cross entropy + 0.1 existence BCE (``enet.lane_loss``), plus ``sad_weight`` x the
SAD loss from step ``sad_start`` on (ENet-SAD switches distillation on once the network has
learnt something worth distilling). Adam with the poly learning-rate decay of the ENet-SAD code.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from hybridtrack.perception.dataset import in_memory, scaled_camera
from hybridtrack.perception.segmenter import INPUT_HEIGHT, INPUT_WIDTH, PAD_HEIGHT, prepare


@dataclass(frozen=True)
class TrainConfig:
    steps: int = 3000
    batch: int = 6
    lr: float = 2e-3  # Adam, decayed as (1 - step / steps) ** 0.9
    frames: int = 3600  # training frames rendered from random roads
    seed: int = 0
    sad_start: int = 1800  # step from which the SAD loss is on
    sad_weight: float = 0.1
    augment_p: float = 0.15  # probability of each augmentation family
    checkpoint_every: int = 250
    threads: int = 2  # torch threads (both cores here)


def _batch(images, labels, present, idx, augment, step_seed: int):
    import torch

    xs, ys = [], []
    if augment is not None:
        augment.set_random_seed(step_seed)
    for i in idx:
        img = augment(image=images[i])["image"] if augment is not None else images[i]
        xs.append(prepare(img)[0])
        ys.append(np.pad(labels[i], ((0, PAD_HEIGHT - INPUT_HEIGHT), (0, 0)), mode="edge"))
    return (torch.from_numpy(np.stack(xs)), torch.from_numpy(np.stack(ys).astype(np.int64)),
            torch.from_numpy(present[idx]))


def train(config: TrainConfig, out_dir: str | Path, resume: bool = False,
          on_step: Callable[[int, float], None] | None = None, on_frame: Callable[[], None] | None = None,
          data=None) -> dict:
    """Train; returns {"losses": [...], "steps": n}. Writes ``checkpoint.pt`` every
    ``checkpoint_every`` steps and at the end, and ``config.json``. ``data``: pre-rendered
    (images, labels, present), else ``config.frames`` frames are rendered."""
    import torch

    from hybridtrack.perception.augment import make_augment
    from hybridtrack.perception.enet import EnetSad, lane_loss, sad_loss

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    model = EnetSad()
    opt = torch.optim.Adam(model.parameters(), lr=config.lr)
    start, losses = 0, []
    ckpt = out / "checkpoint.pt"
    if resume and ckpt.is_file():
        state = torch.load(ckpt, map_location="cpu", weights_only=False)
        if state["config"] != asdict(config):
            raise ValueError(f"{ckpt} was written with another configuration: {state['config']}")
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        start, losses = state["step"], state["losses"]
    (out / "config.json").write_text(json.dumps(asdict(config), indent=2))
    images, labels, present = data if data is not None else in_memory(
        scaled_camera(INPUT_WIDTH, INPUT_HEIGHT), config.frames, config.seed, "random", on_frame)
    augment = make_augment(config.seed, config.augment_p) if config.augment_p > 0 else None

    def save(step: int) -> None:
        torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(), "step": step, "losses": losses,
                    "config": asdict(config)}, ckpt)

    model.train()
    for step in range(start, config.steps):
        for g in opt.param_groups:
            g["lr"] = config.lr * (1.0 - step / config.steps) ** 0.9
        rng = np.random.default_rng([config.seed, step])
        step_seed = config.seed * 1_000_003 + step  # dropout and augmentation of this step
        torch.manual_seed(step_seed)
        idx = rng.integers(0, len(images), config.batch)
        x, y, p = _batch(images, labels, present, idx, augment, step_seed)
        use_sad = step >= config.sad_start
        if use_sad:
            seg, exist, maps = model(x, attention=True)
            loss = lane_loss(seg, exist, y, p) + config.sad_weight * sad_loss(maps)
        else:
            seg, exist = model(x)
            loss = lane_loss(seg, exist, y, p)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
        if on_step is not None:
            on_step(step + 1, losses[-1])
        if (step + 1) % config.checkpoint_every == 0:
            save(step + 1)
    save(config.steps)
    return {"losses": losses, "steps": config.steps}


def load_model(checkpoint: str | Path):
    import torch

    from hybridtrack.perception.enet import EnetSad

    state = torch.load(checkpoint, map_location="cpu", weights_only=False)
    model = EnetSad()
    model.load_state_dict(state["model"])
    return model.eval()


TIE_TOLERANCE = 1e-5  # relative: max-pool inputs closer than this are a tie that rounding may break either way


def export_onnx(model, path: str | Path) -> float:
    """Export to ONNX (one input 'image' (1, 3, 120, 328); outputs 'seg', 'exist'); returns the
    largest difference between onnxruntime's and PyTorch's outputs on a test input (see
    ``onnx_difference``: a max-pool near-tie is taken as onnxruntime breaks it)."""
    import contextlib
    import io

    import torch

    model = model.eval()
    x = torch.from_numpy(np.random.default_rng(0).normal(0, 1, (1, 3, PAD_HEIGHT, INPUT_WIDTH)).astype(np.float32))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with contextlib.redirect_stdout(io.StringIO()):  # the exporter reports its passes on stdout
        torch.onnx.export(model, (x,), str(path), input_names=["image"], output_names=["seg", "exist"],
                          opset_version=18, dynamo=True, external_data=False)
    return onnx_difference(model, path, x)[0]


def onnx_difference(model, path: str | Path, x) -> tuple[float, int]:
    """(largest |onnxruntime - PyTorch| over both outputs on input ``x``, number of near-ties).

    ENet's decoder max-unpools with the encoder's max-pool indices, and an argmax is not
    continuous: where two values of a 2 x 2 window are within rounding (a trained model has a few
    such windows per image: one after 20 training steps at seed 1 was 2.5610945 vs 2.5610948 in
    PyTorch, 1 ulp, and equal in onnxruntime, whose convolution and batch norm round differently),
    the two pick different pixels, and the unpooled value lands one pixel off (0.15 in 'seg'). Both
    are right; so the indices of the exported graph's max-pools are read out, and PyTorch is run
    again taking onnxruntime's index at the windows where the two values are within
    ``TIE_TOLERANCE`` of each other. Any other difference of the indices (a real export error)
    stays in PyTorch's run and so in the result."""
    import onnx
    import onnxruntime as ort
    import torch

    graph = onnx.load(str(path))
    pools = [n for n in graph.graph.node if n.op_type == "MaxPool" and len(n.output) == 2 and n.output[1]
             and [int(k) for a in n.attribute if a.name == "kernel_shape" for k in a.ints] == [2, 2]]
    graph.graph.output.extend(onnx.ValueInfoProto(name=n.output[1]) for n in pools)
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    sess = ort.InferenceSession(graph.SerializeToString(), options, providers=["CPUExecutionProvider"])
    got = sess.run(None, {"image": x.numpy()})
    got, ort_indices = got[:2], got[2:]
    torch_pools = [m for m in model.modules() if isinstance(m, torch.nn.MaxPool2d) and m.return_indices]
    if len(ort_indices) != len(torch_pools):
        raise RuntimeError(f"{path}: {len(ort_indices)} max-pools with indices in the ONNX graph, "
                           f"{len(torch_pools)} in the model")

    seen: list[tuple[np.ndarray, np.ndarray]] = []  # each pool's input and PyTorch's indices, in run order

    def record(module, args, out):
        seen.append((args[0].numpy().copy(), out[1].numpy().copy()))

    def run(hook):
        handles = [m.register_forward_hook(hook) for m in torch_pools]
        try:
            with torch.no_grad():
                return [t.numpy() for t in model(x)]
        finally:
            for h in handles:
                h.remove()

    ref = run(record)
    patched, ties = [], 0
    for (inp, idx), flat in zip(seen, ort_indices, strict=True):
        n, c, h, w = inp.shape
        if flat.shape != idx.shape:
            raise RuntimeError(f"{path}: a max-pool's indices are {flat.shape} in ONNX, {idx.shape} in PyTorch")
        plane = flat - (np.arange(n * c).reshape(n, c, 1, 1) * (h * w))  # ONNX's index runs over N, C, H, W
        new, k = near_tie_indices(inp, idx, plane)
        patched.append(new)
        ties += k
    if ties:
        queue = iter(patched)
        ref = run(lambda module, args, out: (out[0], torch.from_numpy(next(queue))))
    return float(max(np.abs(a - b).max() for a, b in zip(got, ref, strict=True))), ties


def near_tie_indices(inp: np.ndarray, mine: np.ndarray, theirs: np.ndarray,
                     tolerance: float = TIE_TOLERANCE) -> tuple[np.ndarray, int]:
    """Max-pool indices (in-plane, as PyTorch's) ``mine`` with ``theirs`` taken where the two point at
    values of ``inp`` (N, C, H, W) within ``tolerance`` (relative, at least absolute) of each other;
    returns them and how many were taken. Where ``theirs`` points elsewhere (or outside the plane),
    ``mine`` stays."""
    n, c, h, w = inp.shape
    values = inp.reshape(n, c, h * w)
    ok = (theirs >= 0) & (theirs < h * w)
    safe = np.where(ok, theirs, mine)
    a = np.take_along_axis(values, mine.reshape(n, c, -1), axis=2).reshape(mine.shape)
    b = np.take_along_axis(values, safe.reshape(n, c, -1), axis=2).reshape(mine.shape)
    take = ok & (safe != mine) & (np.abs(a - b) <= tolerance * np.maximum(1.0, np.abs(a)))
    return np.where(take, safe, mine), int(take.sum())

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


def export_onnx(model, path: str | Path) -> float:
    """Export to ONNX (one input 'image' (1, 3, 120, 328); outputs 'seg', 'exist'); returns the
    largest difference between onnxruntime's and PyTorch's outputs on a test input."""
    import contextlib
    import io

    import onnxruntime as ort
    import torch

    model = model.eval()
    x = torch.from_numpy(np.random.default_rng(0).normal(0, 1, (1, 3, PAD_HEIGHT, INPUT_WIDTH)).astype(np.float32))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with contextlib.redirect_stdout(io.StringIO()):  # the exporter reports its passes on stdout
        torch.onnx.export(model, (x,), str(path), input_names=["image"], output_names=["seg", "exist"],
                          opset_version=18, dynamo=True, external_data=False)
    with torch.no_grad():
        ref = [t.numpy() for t in model(x)]
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = sess.run(None, {"image": x.numpy()})
    return float(max(np.abs(a - b).max() for a, b in zip(got, ref, strict=True)))

"""``hybridtrack lanes eval``: the CULane F1 of a model on the held-out synthetic test set.

The test set: ``frames`` frames of the nine built-in scenarios (training only ever sees random
roads), seed 1000, at the network's resolution, so the metric's 30 px lane width is 6 px here
(it scales with the image width). A CULane-format root (``data``) is read instead when given:
the predictions are scaled to its image size.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hybridtrack.perception.metric import F1Counter, lanes_from_labels
from hybridtrack.perception.segmenter import INPUT_HEIGHT, INPUT_WIDTH, EnetSegmenter, decode

TEST_SEED = 1000


def evaluate(model: str | Path | None = None, data: str | Path | None = None, split: str = "test",
             frames: int = 300, progress: Callable[[int, int], None] | None = None) -> dict:
    seg = EnetSegmenter(model, threads=1)
    counter, times = F1Counter(), []

    def one(image: np.ndarray, gt: list[np.ndarray]) -> None:
        t0 = time.perf_counter()
        out = seg.run(image)
        times.append(time.perf_counter() - t0)
        labels, prob = decode(*out)
        pred = lanes_from_labels(labels, prob)
        h, w = image.shape[:2]
        sx, sy = w / INPUT_WIDTH, h / INPUT_HEIGHT  # network pixel centres -> image pixel centres
        pred = [np.column_stack([(p[:, 0] + 0.5) * sx - 0.5, (p[:, 1] + 0.5) * sy - 0.5]) for p in pred]
        counter.add(pred, gt, h, w)

    if data is not None:
        from hybridtrack.perception.culane import CulaneDataset

        ds = CulaneDataset(data, split)
        n, source = len(ds), f"{data} ({split})"
        for i in range(n):
            one(ds.image(i), ds.lanes(i))
            if progress:
                progress(i + 1, n)
    else:
        from hybridtrack.perception.dataset import render_frames, scaled_camera

        n, source = frames, f"synthetic test set: built-in scenarios, seed {TEST_SEED}"
        cam = scaled_camera(INPUT_WIDTH, INPUT_HEIGHT)
        for i, (_, f) in enumerate(render_frames(cam, frames, TEST_SEED, "builtin")):
            one(f.image, [lane for lane in f.lanes if lane is not None])
            if progress:
                progress(i + 1, n)
    return {"model": str(seg.path), "data": source, "frames": n, "f1": counter.f1, "precision": counter.precision,
            "recall": counter.recall, "tp": counter.tp, "fp": counter.fp, "fn": counter.fn,
            "infer_ms_median": float(np.median(times) * 1e3)}

"""onnxruntime time of one ENet-SAD frame with ReLU (the default) and with ENet's PReLU.

    python tools/enet_activation_timing.py

Both untrained (the weights do not change the time), exported as ``lanes train`` exports, one
onnxruntime thread, median of 40 runs on a 328 x 120 input. The figure in enet.py and
docs/perception.md (PReLU 32 vs ReLU 20 ms) is this script's.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
import onnxruntime as ort
import torch

from hybridtrack.perception.enet import EnetSad
from hybridtrack.perception.train import export_onnx


def median_ms(path: Path) -> float:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    x = np.random.default_rng(0).normal(0, 1, (1, 3, 120, 328)).astype(np.float32)
    times = []
    for _ in range(45):
        t0 = time.perf_counter()
        sess.run(None, {"image": x})
        times.append(time.perf_counter() - t0)
    return float(np.median(times[5:]) * 1e3)


def main() -> None:
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        for act in ("relu", "prelu"):
            torch.manual_seed(0)
            path = Path(tmp) / f"{act}.onnx"
            export_onnx(EnetSad(activation=act), path)
            print(f"{act:6s} {median_ms(path):6.1f} ms (median, one onnxruntime thread)")


if __name__ == "__main__":
    main()

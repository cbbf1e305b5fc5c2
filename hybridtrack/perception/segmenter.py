"""ENet-SAD at run time: the exported ONNX model through onnxruntime (no torch needed).

The network sees the camera at a fifth of CULane's resolution, 328 x 118 px (the same lens and
mount, so the label image scales back exactly to 1640 x 590 for the lane pipeline), padded to
328 x 120 (ENet needs multiples of 8). Why this size: one onnxruntime thread on this machine
segments it in about 20 ms (the target is 25 ms), and a lane 16 px wide at 1640 px is still
3 px wide here.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import cv2
import numpy as np

from hybridtrack.errors import HybridtrackError
from hybridtrack.sensors.camera import IMAGE_HEIGHT, IMAGE_WIDTH

INPUT_WIDTH, INPUT_HEIGHT = 328, 118  # [px] camera image the network sees (1640 x 590 / 5)
PAD_HEIGHT = 120  # [px] rows after padding to a multiple of 8
MEAN = np.array([0.485, 0.456, 0.406], np.float32) * 255.0  # RGB (ImageNet statistics, as ENet-SAD)
STD = np.array([0.229, 0.224, 0.225], np.float32) * 255.0


class ModelError(HybridtrackError):
    """A segmentation model file is missing or does not load."""


class SegmentationInputError(HybridtrackError):
    """An image the segmenter cannot take (wrong shape, channels or type)."""


def default_model_path() -> Path:
    return Path(str(resources.files("hybridtrack.perception") / "weights" / "enet_sad.onnx"))


def prepare(image: np.ndarray) -> np.ndarray:
    """A BGR uint8 camera image (H, W, 3) -> the network input (1, 3, 120, 328) float32."""
    if not isinstance(image, np.ndarray) or image.ndim != 3 or image.shape[2] != 3:
        shape = getattr(image, "shape", None)
        raise SegmentationInputError(f"the segmenter needs a colour image of shape (H, W, 3), got {shape}")
    if image.dtype != np.uint8:
        raise SegmentationInputError(f"the segmenter needs a uint8 image, got {image.dtype}")
    if image.shape[:2] != (INPUT_HEIGHT, INPUT_WIDTH):
        image = cv2.resize(image, (INPUT_WIDTH, INPUT_HEIGHT), interpolation=cv2.INTER_AREA)
    x = (image[:, :, ::-1].astype(np.float32) - MEAN) / STD
    x = np.pad(x, ((0, PAD_HEIGHT - INPUT_HEIGHT), (0, 0), (0, 0)), mode="edge")
    return np.ascontiguousarray(x.transpose(2, 0, 1)[None])


def decode(seg: np.ndarray, exist: np.ndarray, threshold: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Network outputs (1, 5, 120, 328), (1, 4) -> (labels (118, 328) uint8, lane probabilities (4,)).

    A lane whose existence probability is below ``threshold`` is removed from the labels."""
    labels = np.argmax(seg[0, :, :INPUT_HEIGHT], axis=0).astype(np.uint8)
    prob = 1.0 / (1.0 + np.exp(-exist[0]))
    for k in np.flatnonzero(prob < threshold):
        labels[labels == k + 1] = 0
    return labels, prob


class EnetSegmenter:
    """Camera image -> CULane label image, with onnxruntime on ``threads`` threads."""

    def __init__(self, model: str | Path | None = None, threads: int = 1):
        import onnxruntime as ort

        path = Path(model) if model is not None else default_model_path()
        if not path.is_file():
            raise ModelError(f"segmentation model {path}: no such file (train one with `hybridtrack lanes train`)")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        opts.log_severity_level = 3
        try:
            self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own exception types
            raise ModelError(f"segmentation model {path}: does not load as ONNX ({exc})") from exc
        inputs = self.session.get_inputs()
        if len(inputs) != 1 or list(inputs[0].shape[1:]) != [3, PAD_HEIGHT, INPUT_WIDTH]:
            raise ModelError(f"segmentation model {path}: expected one input of shape (N, 3, {PAD_HEIGHT}, "
                             f"{INPUT_WIDTH}), got {[i.shape for i in inputs]}")
        self.path = path
        self._input = inputs[0].name

    def run(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Raw outputs (seg logits (1, 5, 120, 328), existence logits (1, 4))."""
        seg, exist = self.session.run(None, {self._input: prepare(image)})
        return seg, exist

    def segment(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(labels (118, 328) uint8, lane probabilities (4,))."""
        return decode(*self.run(image))

    def lane_labels(self, image: np.ndarray, width: int = IMAGE_WIDTH, height: int = IMAGE_HEIGHT) -> np.ndarray:
        """The label image the lane pipeline reads: ``segment``'s labels scaled (nearest) to CULane's
        1640 x 590 (the same lens and mount, so the scaling is exact)."""
        labels, _ = self.segment(image)
        return cv2.resize(labels, (width, height), interpolation=cv2.INTER_NEAREST)

"""ENet-SAD at run time: the exported ONNX model through onnxruntime (no torch needed).

The network sees a camera image of 328 x 118 px (padded to 328 x 120: ENet needs multiples of
8), a fifth of the Ioniq camera's 1640 x 590 on which it was trained (perception/dataset.py).
Why this size: one onnxruntime thread on this machine segments it in about 20 ms (the target is
25 ms), and a lane 16 px wide at 1640 px is still 3 px wide here.

Another camera (``lane_labels(image, camera)``): the network sees the window of the camera image
with its own aspect, 328 : 118 (``input_window``), the full width of a taller image (the full
height of a wider one), scaled uniformly, so that the road keeps the proportions it had in
training. Squeezing a 1164 x 874 image to 328 x 118 instead flattens every line 2.6 times, and
the network then finds one line of comma2k19's preview frame where the window finds three. The
window's rows are placed so that the horizon (``CameraModel.horizon_v``) falls at the fraction of
its height where it fell in training (45 %). The labels come back at the window's size (nearest
neighbour) into an image of the camera's size, zero outside the window. For the Ioniq's camera
the window is the whole image, a fifth of it exactly.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import cv2
import numpy as np

from hybridtrack.errors import HybridtrackError
from hybridtrack.sensors.camera import CameraModel
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

INPUT_WIDTH, INPUT_HEIGHT = 328, 118  # [px] camera image the network sees (1640 x 590 / 5)
PAD_HEIGHT = 120  # [px] rows after padding to a multiple of 8
MEAN = np.array([0.485, 0.456, 0.406], np.float32) * 255.0  # RGB (ImageNet statistics, as ENet-SAD)
STD = np.array([0.229, 0.224, 0.225], np.float32) * 255.0


class ModelError(HybridtrackError):
    """A segmentation model file is missing or does not load."""


class SegmentationInputError(HybridtrackError):
    """An image the segmenter cannot take (wrong shape, channels or type)."""


def _training_horizon() -> float:
    """Where the horizon fell in the training images, as a fraction of the height from the top:
    the Ioniq's camera (perception/dataset.py renders its frames), (cy - fy tan(pitch)) / H."""
    cam = CameraModel.from_vehicle(IONIQ_ELECTRIC_2020)
    return cam.horizon_v / cam.height


TRAINING_HORIZON = _training_horizon()  # [-] 0.45


def input_window(camera: CameraModel) -> tuple[int, int, int, int]:
    """(u0, v0, width, height) [px]: the window of ``camera``'s image the network sees, with the
    network's aspect 328 : 118. A wider image gives its full height, centred on the principal point's
    column; a taller one its full width, with the horizon at ``TRAINING_HORIZON`` of the window's
    height; either clamped to the image."""
    w_img, h_img = camera.width, camera.height
    if w_img * INPUT_HEIGHT >= h_img * INPUT_WIDTH:  # as wide or wider than the network's aspect
        h = h_img
        w = min(w_img, round(h_img * INPUT_WIDTH / INPUT_HEIGHT))
        u0 = min(max(round(camera.cx + 0.5 - w / 2.0), 0), w_img - w)
        return u0, 0, w, h
    w = w_img
    h = min(h_img, round(w_img * INPUT_HEIGHT / INPUT_WIDTH))
    v0 = min(max(round(camera.horizon_v + 0.5 - TRAINING_HORIZON * h), 0), h_img - h)
    return 0, v0, w, h


def network_camera(camera: CameraModel) -> CameraModel:
    """The camera of the image the network sees: ``camera``'s ``input_window`` at 328 x 118 px
    (the simulator renders its RGB frames with it)."""
    u0, v0, w, h = input_window(camera)
    cam = camera if (u0, v0, w, h) == (0, 0, camera.width, camera.height) else camera.cropped(u0, v0, w, h)
    return cam.resized(INPUT_WIDTH, INPUT_HEIGHT)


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

    def lane_labels(self, image: np.ndarray, camera: CameraModel | None = None) -> np.ndarray:
        """The label image the lane pipeline reads, at ``camera``'s size (default: the Ioniq's).

        ``image`` is the camera's own image (H x W), whose ``input_window`` the network sees, or
        that window already at the network's 328 x 118 (the simulator's frames,
        ``network_camera``). ``segment``'s labels are scaled (nearest) back to the window, and the
        rest of the image is background."""
        cam = camera if camera is not None else CameraModel.from_vehicle(IONIQ_ELECTRIC_2020)
        shape = getattr(image, "shape", None)
        if not isinstance(image, np.ndarray) or image.ndim != 3:
            raise SegmentationInputError(f"the segmenter needs a colour image of shape (H, W, 3), got {shape}")
        u0, v0, w, h = input_window(cam)
        if image.shape[:2] == (cam.height, cam.width):
            image = image[v0 : v0 + h, u0 : u0 + w]
        elif image.shape[:2] != (INPUT_HEIGHT, INPUT_WIDTH):
            raise SegmentationInputError(f"a camera image of {image.shape[1]} x {image.shape[0]} px is neither the "
                                         f"camera's {cam.width} x {cam.height} nor the network's {INPUT_WIDTH} x "
                                         f"{INPUT_HEIGHT} (give the vehicle whose camera took it)")
        labels, _ = self.segment(image)
        window = cv2.resize(labels, (w, h), interpolation=cv2.INTER_NEAREST)
        if (w, h) == (cam.width, cam.height):
            return window
        out = np.zeros((cam.height, cam.width), np.uint8)
        out[v0 : v0 + h, u0 : u0 + w] = window
        return out

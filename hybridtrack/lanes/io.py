"""Reading and writing CULane-style label PNGs (0 background, 1..4 lane lines)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from hybridtrack.lanes.pipeline import LaneImageError, validate_labels


def imread_checked(path: str | Path, what: str, error: type[Exception], flags: int = cv2.IMREAD_UNCHANGED
                   ) -> np.ndarray:
    """cv2.imread with ``error`` ("<what> <path>: ...") for a missing or unreadable file."""
    p = Path(path)
    if not p.is_file():
        raise error(f"{what} {p}: no such file")
    img = cv2.imread(str(p), flags)
    if img is None:
        raise error(f"{what} {p}: not a readable image (corrupt or not an image file)")
    return img


def read_label_png(path: str | Path, shape: tuple[int, int] | None = None) -> np.ndarray:
    """A label image from a PNG file, of ``shape`` (H, W: the camera's; default CULane's 590 x 1640);
    a clear error for a missing, unreadable or wrong file."""
    p = Path(path)
    img = imread_checked(p, "label image", LaneImageError)
    if img.ndim == 3:
        if img.shape[2] in (3, 4) and np.array_equal(img[:, :, 0], img[:, :, 1]) and np.array_equal(
                img[:, :, 0], img[:, :, 2]):
            img = img[:, :, 0]  # a grey image saved as RGB
        else:
            raise LaneImageError(f"label image {p}: must have one channel of labels 0..4, got {img.shape[2]} "
                                 "channels")
    try:
        return validate_labels(img) if shape is None else validate_labels(img, shape)
    except LaneImageError as exc:
        raise LaneImageError(f"label image {p}: {exc}") from exc


def write_label_png(path: str | Path, labels: np.ndarray) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(p), validate_labels(labels, None)):
        raise LaneImageError(f"label image {p}: could not be written")
    return p

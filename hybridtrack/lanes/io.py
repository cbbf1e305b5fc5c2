"""Reading and writing CULane-style label PNGs (0 background, 1..4 lane lines)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from hybridtrack.lanes.pipeline import LaneImageError, validate_labels


def read_label_png(path: str | Path) -> np.ndarray:
    """A label image from a PNG file; a clear error for a missing, unreadable or wrong file."""
    p = Path(path)
    if not p.is_file():
        raise LaneImageError(f"label image {p}: no such file")
    img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise LaneImageError(f"label image {p}: not a readable image file")
    if img.ndim == 3:
        if img.shape[2] in (3, 4) and np.array_equal(img[:, :, 0], img[:, :, 1]) and np.array_equal(
                img[:, :, 0], img[:, :, 2]):
            img = img[:, :, 0]  # a grey image saved as RGB
        else:
            raise LaneImageError(f"label image {p}: must have one channel of labels 0..4, got {img.shape[2]} "
                                 "channels")
    try:
        return validate_labels(img)
    except LaneImageError as exc:
        raise LaneImageError(f"label image {p}: {exc}") from exc


def write_label_png(path: str | Path, labels: np.ndarray) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(p), validate_labels(labels)):
        raise LaneImageError(f"label image {p}: could not be written")
    return p

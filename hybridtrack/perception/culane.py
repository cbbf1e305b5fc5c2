"""The CULane data format: writing our synthetic frames in it, and reading real data sets.

A CULane-format root holds, for every frame, ``<dir>/<name>.jpg`` (the image),
``<dir>/<name>.lines.txt`` (one lane per line: ``x y x y ...`` in pixels, from the bottom of the
image up) and ``laneseg_label_w16/<dir>/<name>.png`` (0 background, 1..4 the lanes from left to
right), and list files ``list/<split>_gt.txt`` with lines
``/<dir>/<name>.jpg /laneseg_label_w16/<dir>/<name>.png e1 e2 e3 e4`` (e = which of the four
lanes exist). CULane itself, TuSimple converted to it, or a user's own data read the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from hybridtrack.errors import HybridtrackError
from hybridtrack.lanes.io import imread_checked

LABEL_DIR = "laneseg_label_w16"


class CulaneError(HybridtrackError):
    """A CULane-format file is missing or malformed."""


@dataclass(frozen=True)
class CulaneItem:
    image: Path
    labels: Path | None
    present: tuple[int, int, int, int]

    @property
    def lines(self) -> Path:
        return self.image.with_suffix(".lines.txt")


def write_lines(path: Path, lanes: list[np.ndarray | None]) -> None:
    with open(path, "w", encoding="ascii") as f:
        for pts in lanes:
            if pts is not None:
                f.write(" ".join(f"{u:.3f} {v:.3f}" for u, v in pts) + "\n")


def read_lines(path: str | Path) -> list[np.ndarray]:
    """The lanes of a ``.lines.txt`` file, each (K, 2) pixel points."""
    p = Path(path)
    if not p.is_file():
        raise CulaneError(f"lane file {p}: no such file")
    lanes = []
    for n, line in enumerate(p.read_text(encoding="ascii", errors="replace").splitlines(), 1):
        if not line.strip():
            continue
        try:
            vals = [float(v) for v in line.split()]
        except ValueError as exc:
            raise CulaneError(f"lane file {p}, line {n}: not a list of numbers ({exc})") from exc
        if len(vals) % 2 or len(vals) < 4:
            raise CulaneError(f"lane file {p}, line {n}: needs x y pairs, at least two points, got {len(vals)} "
                              "numbers")
        pts = np.array(vals).reshape(-1, 2)
        if not np.isfinite(pts).all():
            raise CulaneError(f"lane file {p}, line {n}: NaN or infinite coordinates")
        lanes.append(pts)
    return lanes


class CulaneWriter:
    """Writes frames into a CULane-format root under ``<root>/<folder>/``, and the list file."""

    def __init__(self, root: str | Path, split: str, folder: str = "synthetic"):
        self.root, self.split, self.folder = Path(root), split, folder
        (self.root / folder).mkdir(parents=True, exist_ok=True)
        (self.root / LABEL_DIR / folder).mkdir(parents=True, exist_ok=True)
        (self.root / "list").mkdir(parents=True, exist_ok=True)
        self.entries: list[str] = []

    def add(self, name: str, image: np.ndarray, labels: np.ndarray, lanes: list[np.ndarray | None]) -> None:
        rel_img, rel_lab = f"/{self.folder}/{name}.jpg", f"/{LABEL_DIR}/{self.folder}/{name}.png"
        if not cv2.imwrite(str(self.root / rel_img[1:]), image, [cv2.IMWRITE_JPEG_QUALITY, 95]):
            raise CulaneError(f"could not write {self.root / rel_img[1:]}")
        cv2.imwrite(str(self.root / rel_lab[1:]), labels)
        write_lines(self.root / self.folder / f"{name}.lines.txt", lanes)
        flags = " ".join(str(int(lane is not None)) for lane in lanes)
        self.entries.append(f"{rel_img} {rel_lab} {flags}")

    def close(self) -> Path:
        path = self.root / "list" / f"{self.split}_gt.txt"
        path.write_text("\n".join(self.entries) + "\n", encoding="ascii")
        return path


class CulaneDataset:
    """The items of one list file of a CULane-format root (``list/<split>_gt.txt``, or
    ``list/<split>.txt`` with images only)."""

    def __init__(self, root: str | Path, split: str = "test"):
        self.root = Path(root)
        if not self.root.is_dir():
            raise CulaneError(f"CULane root {self.root}: no such folder")
        gt, plain = self.root / "list" / f"{split}_gt.txt", self.root / "list" / f"{split}.txt"
        path = gt if gt.is_file() else plain
        if not path.is_file():
            raise CulaneError(f"CULane root {self.root}: no list file {gt.relative_to(self.root)} or "
                              f"{plain.relative_to(self.root)}")
        self.items: list[CulaneItem] = []
        for n, line in enumerate(path.read_text(encoding="ascii", errors="replace").splitlines(), 1):
            parts = line.split()
            if not parts:
                continue
            if len(parts) not in (1, 6):
                raise CulaneError(f"{path}, line {n}: expected 'image' or 'image label e1 e2 e3 e4', got "
                                  f"{len(parts)} fields")
            labels, present = None, (1, 1, 1, 1)
            if len(parts) == 6:
                if any(p not in ("0", "1") for p in parts[2:]):
                    raise CulaneError(f"{path}, line {n}: lane existence flags must be 0 or 1, got {parts[2:]}")
                labels = self.root / parts[1].lstrip("/")
                present = tuple(int(p) for p in parts[2:])
            self.items.append(CulaneItem(self.root / parts[0].lstrip("/"), labels, present))
        if not self.items:
            raise CulaneError(f"{path}: the list is empty")

    def __len__(self) -> int:
        return len(self.items)

    def image(self, i: int) -> np.ndarray:
        return read_image(self.items[i].image)

    def labels(self, i: int) -> np.ndarray:
        item = self.items[i]
        if item.labels is None:
            raise CulaneError(f"{item.image}: the list gives no label image")
        lab = imread_checked(item.labels, "label image", CulaneError, cv2.IMREAD_GRAYSCALE)
        if lab.max() > 4:
            raise CulaneError(f"label image {item.labels}: labels must be 0..4, found {int(lab.max())}")
        return lab

    def lanes(self, i: int) -> list[np.ndarray]:
        return read_lines(self.items[i].lines)


def read_image(path: str | Path) -> np.ndarray:
    """A colour image (H, W, 3) BGR uint8; CulaneError for a missing, corrupt or non-colour file."""
    p = Path(path)
    img = imread_checked(p, "image", CulaneError)
    if img.ndim != 3 or img.shape[2] != 3:
        channels = 1 if img.ndim == 2 else img.shape[2]
        raise CulaneError(f"image {p}: needs 3 colour channels, has {channels}")
    return img

"""The CULane metric: lanes drawn 30 px wide (at 1640 px), IoU > 0.5, one-to-one matching.

Each predicted and each ground-truth lane is drawn as a 30 px wide polyline (scaled with the
image width); a prediction and a ground truth match when the IoU of their masks exceeds 0.5, and
the matching is one-to-one (Hungarian assignment on the IoU, scipy). Over a data set:
precision = TP / (TP + FP), recall = TP / (TP + FN), F1 their harmonic mean.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from hybridtrack.perception.render import ROW_STEP_590
from hybridtrack.sensors.camera import IMAGE_HEIGHT, IMAGE_WIDTH

LANE_WIDTH_1640 = 30  # [px]
IOU_THRESHOLD = 0.5


@dataclass
class F1Counter:
    tp: int = 0
    fp: int = 0
    fn: int = 0

    def add(self, pred: list[np.ndarray], gt: list[np.ndarray], height: int, width: int) -> None:
        tp = match_lanes(pred, gt, height, width)
        self.tp += tp
        self.fp += len(pred) - tp
        self.fn += len(gt) - tp

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else 0.0

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else 0.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0


def _mask(pts: np.ndarray, height: int, width: int, thickness: int) -> np.ndarray:
    m = np.zeros((height, width), np.uint8)
    cv2.polylines(m, [np.round(pts).astype(np.int32)], False, 1, thickness)
    return m.astype(bool)


def match_lanes(pred: list[np.ndarray], gt: list[np.ndarray], height: int, width: int) -> int:
    """True positives of one image: one-to-one matches with IoU > 0.5."""
    if not pred or not gt:
        return 0
    thick = max(1, round(LANE_WIDTH_1640 * width / IMAGE_WIDTH))
    pm = [_mask(p, height, width, thick) for p in pred]
    gm = [_mask(g, height, width, thick) for g in gt]
    iou = np.zeros((len(pm), len(gm)))
    for i, a in enumerate(pm):
        for j, b in enumerate(gm):
            union = np.logical_or(a, b).sum()
            iou[i, j] = np.logical_and(a, b).sum() / union if union else 0.0
    rows, cols = linear_sum_assignment(-iou)
    return int((iou[rows, cols] > IOU_THRESHOLD).sum())


def lanes_from_labels(labels: np.ndarray, present: np.ndarray | None = None, min_points: int = 3) -> list[np.ndarray]:
    """Lanes from a segmentation label image (as ENet-SAD's prob2lines): for each lane class,
    the mean column of its pixels every 10 rows (of 590); lanes the existence branch denies
    (``present`` <= 0.5) are dropped."""
    h = labels.shape[0]
    step = max(1, round(ROW_STEP_590 * h / IMAGE_HEIGHT))
    out = []
    for k in range(1, 5):
        if present is not None and present[k - 1] <= 0.5:
            continue
        pts = []
        for v in range(h - 1, -1, -step):
            cols = np.flatnonzero(labels[v] == k)
            if len(cols):
                pts.append((float(cols.mean()), float(v)))
        if len(pts) >= min_points:
            out.append(np.array(pts))
    return out

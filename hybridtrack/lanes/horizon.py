"""The camera's pitch and yaw from the lane lines of one image: where straight lines meet.

On a straight, flat road the painted lines are parallel on the ground, so their images meet at
one point, the vanishing point (u_vp, v_vp) of the road's direction. With the pinhole of
``CameraModel`` (no roll) the optical axis lies ``pitch`` below and ``yaw`` to the right of that
direction::

    pitch = atan((cy - v_vp) / fy)        yaw = atan((u_vp - cx) / fx)

The lines come from the segmentation (which pixels belong to which line) and the paint (where the
line is, to the pixel): the bright narrow ridges of a grey top-hat (a 1 x 25 px opening removed
from the image) inside each dilated lane label are fitted with u = a + b v by least squares (one
pass, then again without the pixels beyond three standard deviations), and the vanishing point
is the least-squares meeting point of the lines. This is how the comma2k19 RAV4's camera pitch
was estimated (its vehicle file): a calibration estimate from one frame, good to the degree the
road there is straight and flat.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from hybridtrack.errors import HybridtrackError
from hybridtrack.sensors.camera import CameraModel


class HorizonError(HybridtrackError):
    """Too few lane lines (or paint pixels on them) to find where they meet."""


@dataclass(frozen=True)
class Horizon:
    u: float  # [px] vanishing point of the road's direction
    v: float  # [px]
    pitch: float  # [rad] optical axis below the road's direction
    yaw: float  # [rad] optical axis to the right of it
    lines: dict  # label -> (a, b, pixels) of u = a + b v
    residuals: tuple[float, ...]  # [px] each line's distance from the vanishing point


def vanishing_point(image: np.ndarray, labels: np.ndarray, camera: CameraModel, min_pixels: int = 100,
                    paint_contrast: float = 30.0) -> Horizon:
    """The vanishing point of the lane lines of a BGR ``image`` (labels 1..4 at the image's size),
    and the pitch and yaw it gives ``camera``. Lines with fewer than ``min_pixels`` paint pixels
    (top-hat above ``paint_contrast`` grey levels) are left out; at least two are needed."""
    if image.shape[:2] != labels.shape or image.shape[:2] != (camera.height, camera.width):
        raise HorizonError(f"image {image.shape[1]} x {image.shape[0]}, labels {labels.shape[1]} x {labels.shape[0]} "
                           f"and camera {camera.width} x {camera.height} px must be of one size")
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    paint = cv2.morphologyEx(grey, cv2.MORPH_TOPHAT, np.ones((1, 25), np.uint8)) > paint_contrast
    lines = {}
    for label in range(1, 5):
        near = cv2.dilate((labels == label).astype(np.uint8), np.ones((9, 9), np.uint8)) > 0
        v, u = np.nonzero(paint & near)
        if len(v) < min_pixels or np.ptp(v) < 10:
            continue
        b, a = np.polyfit(v, u, 1)
        r = u - (a + b * v)
        keep = np.abs(r) <= 3.0 * np.std(r)
        b, a = np.polyfit(v[keep], u[keep], 1)
        lines[label] = (float(a), float(b), int(keep.sum()))
    if len(lines) < 2:
        raise HorizonError(f"{len(lines)} lane line(s) with {min_pixels} paint pixels or more: two are needed")
    ab = np.array([(a, b) for a, b, _ in lines.values()])
    norm = np.hypot(1.0, ab[:, 1])[:, None]
    lhs = np.column_stack([np.ones(len(ab)), -ab[:, 1]]) / norm  # u - b v = a, as unit normals
    rhs = ab[:, 0] / norm[:, 0]
    (u_vp, v_vp), *_ = np.linalg.lstsq(lhs, rhs, rcond=None)
    res = tuple((lhs @ np.array([u_vp, v_vp]) - rhs).tolist())
    return Horizon(u=float(u_vp), v=float(v_vp), pitch=math.atan((camera.cy - v_vp) / camera.fy),
                   yaw=math.atan((u_vp - camera.cx) / camera.fx), lines=lines, residuals=res)


__all__ = ["Horizon", "HorizonError", "vanishing_point"]

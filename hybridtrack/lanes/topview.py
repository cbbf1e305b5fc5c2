"""The top view (IPM): a 300 x 300 px bird's-eye image, the vehicle at the bottom centre.

Column u to the right, row v down. Vehicle-frame metres <-> pixels (SPEC section 1)::

    u = u0 - y / sy        v = v0 - (x - x0) / sx        (u0 = 150, v0 = 299)

so the bottom row is x = x0 (the rear axle by default) and u = 150 is straight ahead. The
homography from the camera image to the top view is computed from the camera's intrinsics and
extrinsics (``from_camera``); ``from_points`` offers the hand-picked four-point form for users
who calibrated that way.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from hybridtrack.sensors.camera import CameraModel


@dataclass(frozen=True)
class TopView:
    size: int = 300  # [px] square
    sy: float = 0.04  # [m/px] lateral
    sx: float = 0.1  # [m/px] longitudinal
    x0: float = 0.0  # [m] vehicle-frame x of the bottom row

    @property
    def u0(self) -> float:
        return self.size / 2.0

    @property
    def v0(self) -> float:
        return self.size - 1.0

    @property
    def x_max(self) -> float:
        return self.x0 + self.v0 * self.sx

    def to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) vehicle-frame metres -> (N, 2) top-view pixels (u, v)."""
        xy = np.atleast_2d(xy)
        return np.column_stack([self.u0 - xy[:, 1] / self.sy, self.v0 - (xy[:, 0] - self.x0) / self.sx])

    def to_metres(self, uv: np.ndarray) -> np.ndarray:
        """(N, 2) top-view pixels (u, v) -> (N, 2) vehicle-frame metres (x, y)."""
        uv = np.atleast_2d(uv)
        return np.column_stack([self.x0 + (self.v0 - uv[:, 1]) * self.sx, (self.u0 - uv[:, 0]) * self.sy])

    def ground_to_top(self) -> np.ndarray:
        """3x3 matrix: [u, v, 1] = M [x, y, 1]."""
        return np.array([[0.0, -1.0 / self.sy, self.u0], [-1.0 / self.sx, 0.0, self.v0 + self.x0 / self.sx],
                         [0.0, 0.0, 1.0]])

    def from_camera(self, camera: CameraModel) -> np.ndarray:
        """Homography camera image -> top view from the camera model (not from picked points)."""
        h = self.ground_to_top() @ np.linalg.inv(camera.ground_homography())
        return h / h[2, 2]

    @staticmethod
    def from_points(image_pts: np.ndarray, top_pts: np.ndarray) -> np.ndarray:
        """Homography from four hand-picked correspondences (image px -> top-view px)."""
        src = np.asarray(image_pts, dtype=np.float32).reshape(4, 2)
        dst = np.asarray(top_pts, dtype=np.float32).reshape(4, 2)
        return cv2.getPerspectiveTransform(src, dst)

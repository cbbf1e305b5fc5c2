"""Camera (Logitech Brio class): the pinhole model from the mount, its fault models and frames.

Frames: the vehicle frame is x forward, y left, z up at the rear-axle centre on the ground; the
camera frame is the computer-vision one (x right, y down, z along the optical axis). Image:
CULane geometry, 1640 x 590, u to the right, v down. The oracle segmentation that renders label
images from the HD map is in ``sensors/oracle.py``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from hybridtrack.vehicle.params import VehicleParams

IMAGE_WIDTH, IMAGE_HEIGHT = 1640, 590  # CULane


@dataclass(frozen=True)
class CameraModel:
    width: int = IMAGE_WIDTH  # [px]
    height: int = IMAGE_HEIGHT  # [px]
    hfov: float = math.radians(90.0)  # [rad] horizontal field of view (Brio, paper Table 1)
    x: float = 1.47  # [m] ahead of the rear axle (2.13 m behind the bumper on the Ioniq)
    y: float = 0.0  # [m]
    height_m: float = 1.55  # [m] above the ground
    pitch: float = math.radians(2.0)  # [rad] optical axis below the horizon

    @staticmethod
    def from_vehicle(params: VehicleParams, pitch: float = math.radians(2.0)) -> CameraModel:
        return CameraModel(x=params.camera_x, height_m=params.camera_height, pitch=pitch)

    def resized(self, width: int, height: int) -> CameraModel:
        """The same lens and mount at another resolution (fx scales with the width)."""
        return dataclasses.replace(self, width=width, height=height)

    @property
    def fx(self) -> float:
        return (self.width / 2.0) / math.tan(self.hfov / 2.0)

    @functools.cached_property
    def K(self) -> np.ndarray:  # noqa: N802 - the usual name
        f = self.fx
        return np.array([[f, 0.0, (self.width - 1) / 2.0], [0.0, f, (self.height - 1) / 2.0], [0.0, 0.0, 1.0]])

    @functools.cached_property
    def R(self) -> np.ndarray:  # noqa: N802
        """Rotation vehicle -> camera (rows: the camera axes in the vehicle frame)."""
        c, s = math.cos(self.pitch), math.sin(self.pitch)
        return np.array([[0.0, -1.0, 0.0], [-s, 0.0, -c], [c, 0.0, -s]])

    @functools.cached_property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.height_m])

    def vehicle_to_camera(self, pts: np.ndarray) -> np.ndarray:
        """(N, 3) vehicle-frame points -> (N, 3) camera-frame points."""
        return (pts - self.position) @ self.R.T

    def ground_to_image(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) ground points (vehicle frame, z = 0) -> (N, 2) pixels (u, v); NaN behind the camera."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        pts = np.empty((len(xy), 3))
        pts[:, :2] = xy
        pts[:, 2] = 0.0
        return self.vehicle_to_image(pts)

    def vehicle_to_image(self, pts: np.ndarray, min_depth: float = 1e-6) -> np.ndarray:
        """(N, 3) vehicle-frame points -> (N, 2) pixels (u, v); NaN nearer the camera plane than
        ``min_depth`` [m] or behind it."""
        pc = self.vehicle_to_camera(pts)
        z = pc[:, 2]
        uv = np.full((len(pts), 2), np.nan)
        np.divide((pc @ self.K.T)[:, :2], z[:, None], out=uv, where=(z > min_depth)[:, None])
        return uv

    def image_to_ground(self, uv: np.ndarray) -> np.ndarray:
        """(N, 2) pixels -> (N, 2) ground points (vehicle frame); NaN above the horizon."""
        uv = np.atleast_2d(np.asarray(uv, dtype=float))
        rays_c = np.column_stack([uv, np.ones(len(uv))]) @ np.linalg.inv(self.K).T
        rays_v = rays_c @ self.R  # camera -> vehicle (R is orthonormal)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = -self.height_m / rays_v[:, 2]
        pts = self.position + lam[:, None] * rays_v
        pts[(rays_v[:, 2] >= -1e-9) | ~np.isfinite(lam)] = np.nan
        return pts[:, :2]

    def ground_homography(self) -> np.ndarray:
        """H with [u, v, 1]^T ~ H [x, y, 1]^T for ground points (vehicle frame, metres)."""
        r = self.R
        t = -r @ self.position
        return self.K @ np.column_stack([r[:, 0], r[:, 1], t])


@dataclass(frozen=True)
class CameraFaults:
    """Fault models of the oracle segmentation; probabilities per frame."""

    dropout: float = 0.02  # a frame that never arrives
    occlusion: float = 0.15  # a vehicle ahead hides part of the lines
    false_blob: float = 0.05  # a spurious blob of a lane label

    @staticmethod
    def none() -> CameraFaults:
        return CameraFaults(0.0, 0.0, 0.0)


@dataclass(frozen=True)
class LaneFrame:
    stamp: float  # [s] exposure time
    labels: np.ndarray | None  # (590, 1640) uint8, None for a dropped frame (or an RGB frame)
    lines_visible: int  # how many of the four label slots have paint in view
    image: np.ndarray | None = None  # (H, W, 3) uint8 BGR camera image (perception "enet")

    @property
    def dropped(self) -> bool:
        return self.labels is None and self.image is None

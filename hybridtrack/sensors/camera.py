"""Camera: the pinhole model from the vehicle's camera parameters, its fault models and frames.

Frames: the vehicle frame is x forward, y left, z up at the rear-axle centre on the ground; the
camera frame is the computer-vision one (x right, y down, z along the optical axis). Image: u to
the right, v down, at the size of the vehicle's camera (``VehicleParams.camera``; the Ioniq's is
CULane's geometry, 1640 x 590). The oracle segmentation that renders label images from the HD map
is in ``sensors/oracle.py``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from hybridtrack.vehicle.params import CameraParams, VehicleParams

IMAGE_WIDTH, IMAGE_HEIGHT = 1640, 590  # [px] CULane's image size (and the Ioniq camera's)
_DEFAULT = CameraParams()  # the Ioniq's camera


@dataclass(frozen=True)
class CameraModel:
    """A pinhole camera on the vehicle: K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (pixel centres at
    whole numbers), at (x, y, height_m) in the vehicle frame, looking straight ahead with its optical
    axis ``pitch`` below the horizon. ``from_vehicle`` builds it from a vehicle's ``CameraParams``."""

    width: int = IMAGE_WIDTH  # [px]
    height: int = IMAGE_HEIGHT  # [px]
    fx: float = _DEFAULT.fx  # [px] 90 deg horizontal field of view at 1640 px (Brio, paper Table 1)
    fy: float = _DEFAULT.fy  # [px]
    cx: float = _DEFAULT.cx  # [px] principal point
    cy: float = _DEFAULT.cy  # [px]
    x: float = 1.47  # [m] ahead of the rear axle (2.13 m behind the bumper on the Ioniq)
    y: float = 0.0  # [m] left of the centre line
    height_m: float = 1.55  # [m] above the ground
    pitch: float = math.radians(2.0)  # [rad] optical axis below the horizon

    @staticmethod
    def from_vehicle(params: VehicleParams) -> CameraModel:
        """The vehicle's camera: its image size, intrinsics, mount (``params.camera``) and pitch."""
        c = params.camera
        return CameraModel(width=c.width_px, height=c.height_px, fx=c.fx, fy=c.fy, cx=c.cx, cy=c.cy,
                           x=params.camera_x, y=c.left, height_m=c.height, pitch=c.pitch)

    def resized(self, width: int, height: int) -> CameraModel:
        """The same lens and mount at another resolution: the image scales by sx = width / W along u
        and sy = height / H along v, so fx' = sx fx, fy' = sy fy and, pixel centres at whole numbers,
        cx' = sx (cx + 1/2) - 1/2 (likewise cy')."""
        w0, h0 = self.width, self.height
        return dataclasses.replace(self, width=width, height=height, fx=self.fx * width / w0, fy=self.fy * height / h0,
                             cx=(self.cx + 0.5) * width / w0 - 0.5, cy=(self.cy + 0.5) * height / h0 - 0.5)

    def cropped(self, u0: int, v0: int, width: int, height: int) -> CameraModel:
        """The camera of the window of ``width`` x ``height`` px whose top-left pixel is (u0, v0):
        the principal point moves by (-u0, -v0), the focal lengths stay."""
        return dataclasses.replace(self, width=width, height=height, cx=self.cx - u0, cy=self.cy - v0)

    @property
    def hfov(self) -> float:
        """[rad] horizontal field of view, 2 atan(W / (2 fx))."""
        return 2.0 * math.atan(self.width / (2.0 * self.fx))

    @property
    def horizon_v(self) -> float:
        """[px] image row of the horizon (a ground point at infinity straight ahead): cy - fy tan(pitch)."""
        return self.cy - self.fy * math.tan(self.pitch)

    @functools.cached_property
    def K(self) -> np.ndarray:  # noqa: N802 - the usual name
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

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
    labels: np.ndarray | None  # (H, W) uint8 at the camera's size, None for a dropped frame (or an RGB frame)
    lines_visible: int  # how many of the four label slots have paint in view
    image: np.ndarray | None = None  # (H, W, 3) uint8 BGR camera image (perception "enet")

    @property
    def dropped(self) -> bool:
        return self.labels is None and self.image is None

"""Camera (Logitech Brio class): pinhole model from the mount, and the oracle lane segmentation.

Frames: the vehicle frame is x forward, y left, z up at the rear-axle centre on the ground; the
camera frame is the computer-vision one (x right, y down, z along the optical axis). Image:
CULane geometry, 1640 x 590, u to the right, v down.

The oracle renders the label image a perfect ENet-SAD would give (0 background, 1..4 =
left-left, left, right, right-right lane line) from the HD map, with optional fault models:
occluding vehicles, frame dropouts and false blobs. Markings absent in the map are absent here.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from hybridtrack.jit import jit
from hybridtrack.maps.hdmap import HDMap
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
        pc = self.vehicle_to_camera(pts)
        z = pc[:, 2]
        uv = np.full((len(xy), 2), np.nan)
        np.divide((pc @ self.K.T)[:, :2], z[:, None], out=uv, where=(z > 1e-6)[:, None])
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


class OracleSegmenter:
    """Renders the label image of the lane lines seen from a vehicle pose, from the HD map."""

    def __init__(self, camera: CameraModel, hdmap: HDMap, faults: CameraFaults | None = None,
                 rng: np.random.Generator | None = None, paint_width: float = 0.15, min_px: float = 5.0,
                 max_range: float = 60.0, reuse_image: bool = False):
        self.camera = camera
        self.hdmap = hdmap
        self.faults = faults or CameraFaults.none()
        if (self.faults.dropout or self.faults.occlusion or self.faults.false_blob) and rng is None:
            raise ValueError("camera fault models need a seeded numpy Generator")
        self.rng = rng
        self.paint_width = paint_width  # [m]
        self.min_px = min_px  # [px] thinnest line drawn (the network's output is never thinner)
        self.max_range = max_range  # [m]
        self._painted = [b.painted() for b in hdmap.boundaries]
        # one image, cleared and drawn again every frame (valid until the next render): for a caller that
        # processes each frame before asking for the next, as the simulator does; no fresh pages to fault in
        self._image = np.zeros((camera.height, camera.width), dtype=np.uint8) if reuse_image else None

    def labels_for(self, s: float, lateral: float) -> dict[int, int]:
        """Boundary index -> CULane label (1..4) for a vehicle at station s, offset ``lateral``."""
        left, right = [], []
        for i, b in enumerate(self.hdmap.boundaries):
            if b.s[0] > s + self.max_range or b.s[-1] < s:
                continue
            if b.s[0] > s + 5.0:  # starts ahead (a layout change): it belongs to the road ahead
                continue
            d = b.offset - lateral
            (left if d > 0 else right).append((abs(d), i))
        out = {}
        for label, (_, i) in zip((2, 1), sorted(left), strict=False):
            out[i] = label
        for label, (_, i) in zip((3, 4), sorted(right), strict=False):
            out[i] = label
        return out

    def render(self, t: float, x: float, y: float, yaw: float, s: float, lateral: float) -> LaneFrame:
        cam = self.camera
        if self.rng is not None and self.rng.random() < self.faults.dropout:
            return LaneFrame(stamp=t, labels=None, lines_visible=0)
        if self._image is None:
            img = np.zeros((cam.height, cam.width), dtype=np.uint8)
        else:
            img = self._image
            img.fill(0)
        c, sn = math.cos(yaw), math.sin(yaw)
        lines = []  # (label, ground outline points, points per painted run) of every line in view
        for i, label in self.labels_for(s, lateral).items():
            b = self.hdmap.boundaries[i]
            ground, counts = _line_outline(b.points, b.s, self._painted[i], s - 2.0, s + self.max_range, x, y, c, sn,
                                           cam.x + 1.0, self.paint_width, self.min_px, cam.x, cam.fx)
            if len(counts):
                lines.append((label, ground, counts))
        visible = set()
        if lines:  # every outline point through one projection, then one polygon per painted run
            uv = cam.ground_to_image(np.concatenate([g for _, g, _ in lines]))
            start = 0
            for label, ground, counts in lines:
                block = uv[start : start + len(ground)]
                start += len(ground)
                polys = _run_polygons(block, counts)
                if polys:
                    cv2.fillPoly(img, polys, int(label))
                    visible.add(label)
        if self.rng is not None:
            self._apply_faults(img)
        return LaneFrame(stamp=t, labels=img, lines_visible=len(visible))

    def strip_polygons(self, vx: np.ndarray, vy: np.ndarray, paint: np.ndarray, stride: int = 5) -> list[np.ndarray]:
        """Image polygons of the painted runs of one line (vehicle-frame points, 0.1 m apart)."""
        ground, counts = _strip_outline(vx, vy, paint, stride, self.paint_width, self.min_px, self.camera.x,
                                        self.camera.fx)
        return _run_polygons(self.camera.ground_to_image(ground), counts) if len(counts) else []

    def _apply_faults(self, img: np.ndarray) -> None:
        rng, f, cam = self.rng, self.faults, self.camera
        if rng.random() < f.occlusion:
            # a car 1.8 m wide, 1.5 m high, 8-30 m ahead in a neighbouring lane or ours
            dist = rng.uniform(8.0, 30.0)
            lat = rng.choice([-3.5, 0.0, 3.5])
            corners = cam.ground_to_image(np.array([[dist + cam.x, lat + 0.9], [dist + cam.x, lat - 0.9]]))
            if np.isfinite(corners).all():
                u0, u1 = int(min(corners[:, 0])), int(max(corners[:, 0]))
                v_bottom = int(corners[0, 1])
                v_top = int(v_bottom - 1.5 * cam.fx / dist)
                img[max(v_top, 0) : max(v_bottom, 0), max(u0, 0) : max(u1, 0)] = 0
        if rng.random() < f.false_blob:
            u = int(rng.uniform(0, cam.width))
            v = int(rng.uniform(cam.height * 0.55, cam.height))
            cv2.ellipse(img, (u, v), (int(rng.uniform(10, 40)), int(rng.uniform(5, 20))), 0.0, 0.0, 360.0,
                        int(rng.integers(1, 5)), -1)


def _run_polygons(uv: np.ndarray, counts: np.ndarray) -> list[np.ndarray]:
    """Image polygons of one line's painted runs: uv holds the left outline of every run, then the
    right one (``_strip_outline``'s order); a run with a point behind the camera is dropped."""
    verts, keep = _polygon_vertices(uv, counts)
    ends = np.cumsum(2 * counts)
    return [verts[e - 2 * k : e] for k, e, ok in zip(counts, ends, keep, strict=True) if ok]


@jit
def _polygon_vertices(uv, counts):
    """Each run's polygon (its left outline forward, its right outline back), rounded to pixels,
    all in one array; and whether every vertex of the run is finite."""
    m = uv.shape[0] // 2
    verts = np.empty((2 * m, 2), dtype=np.int32)
    keep = np.empty(counts.shape[0], dtype=np.bool_)
    start = 0
    for r in range(counts.shape[0]):
        k = counts[r]
        ok = True
        for j in range(k):
            for c in range(2):
                a, b = uv[start + j, c], uv[m + start + j, c]
                ok = ok and np.isfinite(a) and np.isfinite(b)
                verts[2 * start + j, c] = np.int32(np.rint(a)) if np.isfinite(a) else 0
                verts[2 * start + 2 * k - 1 - j, c] = np.int32(np.rint(b)) if np.isfinite(b) else 0
        keep[r] = ok
        start += k
    return verts, keep


@jit
def _line_outline(points, stations, painted, s_from, s_to, x, y, c, sn, min_x, paint_width, min_px, cam_x, fx):
    """``_strip_outline`` of the stretch of a line between two stations, moved into the vehicle frame
    of a rear axle at (x, y) with heading (cos, sin) = (c, sn); paint nearer than ``min_x`` is not seen."""
    lo, hi = np.searchsorted(stations, s_from), np.searchsorted(stations, s_to)
    n = hi - lo
    vx, vy = np.empty(max(n, 0)), np.empty(max(n, 0))
    paint = np.zeros(max(n, 0), dtype=np.bool_)
    for k in range(n):
        dx, dy = points[lo + k, 0] - x, points[lo + k, 1] - y
        vx[k], vy[k] = c * dx + sn * dy, -sn * dx + c * dy
        paint[k] = painted[lo + k] and vx[k] > min_x
    if n < 2:
        return np.empty((0, 2)), np.empty(0, dtype=np.int64)
    return _strip_outline(vx, vy, paint, 5, paint_width, min_px, cam_x, fx)


@jit
def _strip_outline(vx, vy, paint, stride, paint_width, min_px, cam_x, fx):
    """The ground outline of the painted runs of one line (vehicle-frame points 0.1 m apart): run
    ends exact (dash edges at 0.1 m), every ``stride``-th point inside a run, each point offset
    to either side by half the painted width (never thinner than ``min_px`` pixels in the image).
    Returns (left outlines of all runs, then right outlines) and the points per run."""
    n = vx.shape[0]
    picks = np.empty(n, dtype=np.int64)
    counts = np.empty(n, dtype=np.int64)
    m = runs = 0
    a = 0
    while a < n:
        if not paint[a]:
            a += 1
            continue
        b = a
        while b < n and paint[b]:
            b += 1
        if b - a >= 2:  # the run a .. b - 1
            k0 = m
            q = a
            while q < b - 1:
                picks[m] = q
                m += 1
                q += stride
            picks[m] = b - 1
            m += 1
            counts[runs] = m - k0
            runs += 1
        a = b
    out = np.empty((2 * m, 2))
    for j in range(m):
        i = picks[j]
        nx, pv = min(i + 1, n - 1), max(i - 1, 0)
        tx, ty = vx[nx] - vx[pv], vy[nx] - vy[pv]
        norm = np.hypot(tx, ty)
        if norm == 0.0:
            norm = 1.0
        px, py = vx[i], vy[i]
        half = 0.5 * max(paint_width, min_px * max(px - cam_x, 0.1) / fx)
        ox, oy = -ty / norm * half, tx / norm * half
        out[j, 0], out[j, 1] = px + ox, py + oy
        out[m + j, 0], out[m + j, 1] = px - ox, py - oy
    return out, counts[:runs]

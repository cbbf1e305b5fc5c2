"""The oracle lane segmentation: the label image a perfect ENet-SAD would give (0 background,
1..4 = left-left, left, right, right-right lane line), rendered from the HD map for a vehicle
pose, with optional fault models: occluding vehicles, frame dropouts and false blobs. Markings
absent in the map are absent here. The RGB renderer (``perception/render.py``) draws its lines
with the same outlines (``strip_polygons``, ``labels_for``, ``painted``).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from hybridtrack.jit import jit
from hybridtrack.maps.hdmap import HDMap
from hybridtrack.sensors.camera import CameraFaults, CameraModel, LaneFrame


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
        self.painted = [b.painted() for b in hdmap.boundaries]  # per boundary: which of its samples carry paint
        self._extents = [(float(b.s[0]), float(b.s[-1]), float(b.offset)) for b in hdmap.boundaries]
        # one image, cleared and drawn again every frame (valid until the next render): for a caller that
        # processes each frame before asking for the next, as the simulator does; no fresh pages to fault in
        self._image = np.zeros((camera.height, camera.width), dtype=np.uint8) if reuse_image else None
        # nothing is drawn above the horizon (every ground point in front of the camera images below it)
        # nor above the highest false blob: those rows stay zero and are not cleared again
        horizon = camera.horizon_v
        self._clear_from = max(0, min(math.floor(horizon) - 1, int(0.55 * camera.height) - 21))

    def owns(self, image: np.ndarray) -> bool:
        """Whether ``image`` is the one image this segmenter draws every frame into (reuse_image)."""
        return image is self._image and image is not None

    def detach(self, spare: np.ndarray | None = None) -> None:
        """The image the last render returned stays the caller's, unchanged: the next render draws
        into ``spare``, an image this segmenter drew before and the caller has done with (nothing
        above the horizon), or into a new one. For a caller that reads frames after the next render
        (the recorder's encoding thread, bags/recorder.py); without reuse_image every frame is new."""
        if self._image is None:
            return
        if spare is not None and (spare.shape != self._image.shape or spare.dtype != np.uint8):
            raise ValueError(f"a spare label image must be uint8 of shape {self._image.shape}, not {spare.dtype} "
                             f"of shape {spare.shape}")
        self._image = spare if spare is not None else np.zeros_like(self._image)

    def labels_for(self, s: float, lateral: float) -> dict[int, int]:
        """Boundary index -> CULane label (1..4) for a vehicle at station s, offset ``lateral``."""
        left, right = [], []
        for i, (s0, s1, offset) in enumerate(self._extents):
            if s0 > s + self.max_range or s1 < s:
                continue
            if s0 > s + 5.0:  # starts ahead (a layout change): it belongs to the road ahead
                continue
            d = offset - lateral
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
            img[self._clear_from :].fill(0)
        c, sn = math.cos(yaw), math.sin(yaw)
        lines = []  # (label, ground outline points, points per painted run) of every line in view
        for i, label in self.labels_for(s, lateral).items():
            b = self.hdmap.boundaries[i]
            ground, counts = _line_outline(b.points, b.s, self.painted[i], s - 2.0, s + self.max_range, x, y, c, sn,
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
    polys, end = [], 0
    for k, ok in zip(counts.tolist(), keep.tolist(), strict=True):
        end += 2 * k
        if ok:
            polys.append(verts[end - 2 * k : end])
    return polys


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

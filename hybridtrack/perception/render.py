"""Synthetic RGB camera images of a scenario map, with their labels in CULane form.

The camera model is the lane pipeline's (``sensors.camera.CameraModel``, any size and intrinsics); the
scene comes from the HD map: sky or tunnel ceiling, verge or tunnel walls, the road surface
between the outermost boundaries with an asphalt texture, the painted markings (solid and dashed,
white, the centre line yellow, faint ones worn), shadows across the road, vehicles ahead that hide
the lines behind them, tunnel lights, and sensor noise.

Labels follow CULane: up to four lanes (1 left-left, 2 left, 3 right, 4 right-right, by the
lines' offsets from the vehicle, as the oracle segmenter assigns them); each lane is one
polyline through the paint, bridged over dash gaps and behind vehicles (as CULane's annotators
drew them), sampled every 10 rows of CULane's 590 (scaled to the image's height); the label image
draws them 16 px wide at CULane's 1640 px (its segmentation labels), scaled to the image's width.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np

from hybridtrack.geo import world_to_vehicle
from hybridtrack.maps.hdmap import HDMap
from hybridtrack.sensors.camera import IMAGE_HEIGHT, IMAGE_WIDTH, CameraModel, LaneFrame
from hybridtrack.sensors.oracle import OracleSegmenter

LABEL_WIDTH_1640 = 16  # [px] lane width in CULane's label images
ROW_STEP_590 = 10  # [px] CULane samples each lane every 10 rows of 590


@dataclass(frozen=True)
class Look:
    """How one frame looks; ``Look.random`` draws one for training, ``Look.plain`` is neutral."""

    brightness: float = 1.0  # [-] global light
    asphalt: tuple[int, int, int] = (92, 92, 96)  # BGR
    verge: tuple[int, int, int] = (70, 110, 95)  # BGR, grass and gravel
    sky: tuple[int, int, int] = (225, 200, 170)  # BGR
    paint: float = 1.0  # [-] paint contrast (worn or dirty lines < 1)
    texture: float = 0.12  # [-] asphalt texture strength
    shadows: int = 0  # shadows across the road
    vehicles: int = 0  # vehicles ahead
    noise: float = 3.0  # [grey levels] sensor noise sigma
    tunnel: bool = False

    @staticmethod
    def plain(tunnel: bool = False) -> Look:
        return Look(brightness=0.45 if tunnel else 1.0, tunnel=tunnel)

    @staticmethod
    def random(rng: np.random.Generator, tunnel: bool = False) -> Look:
        grey = float(rng.uniform(60, 130))
        tint = rng.uniform(-8, 8, 3)
        return Look(
            brightness=float(rng.uniform(0.3, 0.6) if tunnel else rng.uniform(0.55, 1.3)),
            asphalt=tuple(int(np.clip(grey + t, 0, 255)) for t in tint),
            verge=(int(rng.uniform(40, 120)), int(rng.uniform(70, 150)), int(rng.uniform(60, 140))),
            sky=(int(rng.uniform(170, 255)), int(rng.uniform(160, 235)), int(rng.uniform(130, 220))),
            paint=float(rng.uniform(0.55, 1.0)),
            texture=float(rng.uniform(0.03, 0.25)),
            shadows=int(rng.integers(0, 4)) if not tunnel else 0,
            vehicles=int(rng.integers(0, 4)),
            noise=float(rng.uniform(1.0, 8.0)),
            tunnel=tunnel,
        )


@dataclass
class RenderedFrame:
    image: np.ndarray  # (H, W, 3) uint8, BGR (OpenCV's order)
    labels: np.ndarray  # (H, W) uint8, 0 background, 1..4 lanes
    lanes: list[np.ndarray | None]  # per label 1..4: (K, 2) pixel points (u, v) from the bottom up, or None


class RoadRenderer:
    """Renders a camera frame of ``hdmap`` from a vehicle pose (rear axle x, y, yaw; station s and
    lateral offset on the route)."""

    def __init__(self, camera: CameraModel, hdmap: HDMap, max_range: float = 60.0, bridge: float = 12.0,
                 texture_seed: int = 0):
        self.camera = camera
        self.hdmap = hdmap
        self.max_range = max_range  # [m]
        self.bridge = bridge  # [m] paint gaps up to this long belong to one lane (dashes)
        self._lines = OracleSegmenter(camera, hdmap, paint_width=0.15, min_px=0.0, max_range=max_range)
        self._painted = self._lines.painted
        self._tunnel = hdmap.tags.get("tunnel")
        self._center = np.array([b.kind == "center" for b in hdmap.boundaries])
        h, w = camera.height, camera.width
        noise = np.random.default_rng(texture_seed).normal(0.0, 1.0, (2 * h, 2 * w)).astype(np.float32)
        self._texture = cv2.GaussianBlur(noise, (0, 0), 1.2) * 2.0
        horizon = camera.ground_to_image(np.array([[camera.x + 5000.0, 0.0]]))[0, 1]
        self.horizon = int(np.clip(round(horizon), 0, h - 1)) if np.isfinite(horizon) else 0
        self.label_width = max(2, round(LABEL_WIDTH_1640 * w / IMAGE_WIDTH))

    def in_tunnel(self, s: float) -> bool:
        return bool(self._tunnel is not None and self._tunnel[self.hdmap.index(s)])

    # --- geometry helpers ---
    @staticmethod
    def _to_vehicle(pts: np.ndarray, x: float, y: float, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        v = world_to_vehicle(pts, x, y, yaw)
        return v[:, 0], v[:, 1]

    def _project(self, pts3: np.ndarray) -> np.ndarray:
        """(N, 3) vehicle-frame points -> (N, 2) pixels; NaN within 0.5 m of the camera plane or behind it."""
        return self.camera.vehicle_to_image(pts3, 0.5)

    def _active(self, s: float) -> list[int]:
        return [i for i, b in enumerate(self.hdmap.boundaries) if b.s[0] <= s + 5.0 and b.s[-1] >= s]

    def _window(self, i: int, s: float) -> slice:
        b = self.hdmap.boundaries[i]
        lo, hi = np.searchsorted(b.s, [s - 2.0, s + self.max_range])
        return slice(lo, hi)

    # --- the frame ---
    def render(self, x: float, y: float, yaw: float, s: float, lateral: float, look: Look | None = None,
               rng: np.random.Generator | None = None) -> RenderedFrame:
        look = look or Look.plain(self.in_tunnel(s))
        rng = rng or np.random.default_rng(0)
        cam = self.camera
        h, w = cam.height, cam.width
        img = np.empty((h, w, 3), np.float32)
        top = np.array(look.sky, np.float32) * (0.25 if look.tunnel else 1.0)
        img[: self.horizon] = top
        img[self.horizon :] = np.array((110, 110, 112) if look.tunnel else look.verge, np.float32)
        if not look.tunnel:  # the sky brightens towards the horizon
            ramp = np.linspace(0.85, 1.05, max(self.horizon, 1), dtype=np.float32)[:, None, None]
            img[: self.horizon] *= ramp
        road = np.zeros((h, w), np.uint8)
        active = self._active(s)
        if active:
            offs = [self.hdmap.boundaries[i].offset for i in active]
            left, right = active[int(np.argmax(offs))], active[int(np.argmin(offs))]
            edge = []
            for i, shift in ((left, 0.5), (right, -0.5)):
                b = self.hdmap.boundaries[i]
                win = self._window(i, s)
                vx, vy = self._to_vehicle(b.points[win], x, y, yaw)
                keep = vx > cam.x + 0.3
                edge.append(np.column_stack([vx[keep], vy[keep] + shift]))
            if len(edge[0]) >= 2 and len(edge[1]) >= 2:
                poly = np.vstack([edge[0], edge[1][::-1]])
                uv = cam.ground_to_image(poly)
                uv = uv[np.isfinite(uv).all(axis=1)]
                if len(uv) >= 3:
                    cv2.fillPoly(road, [np.round(uv).astype(np.int32)], 1)
        oy, ox = int(rng.integers(0, h)), int(rng.integers(0, w))
        tex = 1.0 + look.texture * self._texture[oy : oy + h, ox : ox + w]
        on_road = road.astype(bool)
        img[on_road] = np.array(look.asphalt, np.float32) * tex[on_road][:, None]
        if look.tunnel:
            self._tunnel_lights(img, x, y, yaw, s)
        # markings
        paint_img = np.zeros((h, w), np.uint8)
        for i in active:
            win = self._window(i, s)
            b = self.hdmap.boundaries[i]
            vx, vy = self._to_vehicle(b.points[win], x, y, yaw)
            paint = self._painted[i][win] & (vx > cam.x + 0.5)
            if not paint.any():
                continue
            polys = self._lines.strip_polygons(vx, vy, paint, stride=3)
            if polys:  # code: 1 white, 2 yellow (centre line); + 2 where the line is worn (faint)
                code = (2 if self._center[i] else 1) + (2 if (b.marking[win] == 3).any() else 0)
                cv2.fillPoly(paint_img, polys, code, lineType=cv2.LINE_8)
        white = np.array((235, 235, 235), np.float32)
        yellow = np.array((40, 190, 230), np.float32)
        for code, colour, contrast in ((1, white, 1.0), (2, yellow, 1.0), (3, white, 0.45), (4, yellow, 0.45)):
            m = paint_img == code
            if m.any():
                c = look.paint * contrast
                img[m] = img[m] * (1.0 - c) + colour * c
        self._shadows(img, look.shadows, s, x, y, yaw, rng)
        self._vehicles(img, look.vehicles, s, lateral, x, y, yaw, rng)
        img *= look.brightness
        img += rng.normal(0.0, look.noise, img.shape).astype(np.float32)
        image = np.clip(img, 0, 255).astype(np.uint8)
        image = cv2.GaussianBlur(image, (3, 3), 0.6)
        lanes = self.lanes(x, y, yaw, s, lateral)
        return RenderedFrame(image=image, labels=self.label_image(lanes), lanes=lanes)

    def _tunnel_lights(self, img, x, y, yaw, s) -> None:
        r = self.hdmap.route
        for d in np.arange(4.0 - (s % 8.0), self.max_range, 8.0):
            i = self.hdmap.index(s + d)
            vx, vy = self._to_vehicle(np.array([[r.x[i], r.y[i]]]), x, y, yaw)
            uv = self._project(np.array([[vx[0], vy[0], 5.5]]))[0]
            if np.isfinite(uv).all():
                dist = max(vx[0] - self.camera.x, 1.0)
                rad = max(1, int(0.6 * self.camera.fx / dist))
                cv2.ellipse(img, (int(uv[0]), int(uv[1])), (2 * rad, rad), 0.0, 0.0, 360.0, (170, 230, 255), -1)

    def _shadows(self, img, n, s, x, y, yaw, rng) -> None:
        r, cam = self.hdmap.route, self.camera
        for _ in range(n):
            d, length = float(rng.uniform(3.0, 45.0)), float(rng.uniform(1.0, 8.0))
            a, b = self.hdmap.index(s + d), self.hdmap.index(s + d + length)
            if b <= a:
                continue
            span = float(rng.uniform(4.0, 14.0))
            shift = float(rng.uniform(-6.0, 6.0))
            c, sn = np.cos(r.yaw[a:b]), np.sin(r.yaw[a:b])
            px, py = r.x[a:b], r.y[a:b]
            side1 = np.column_stack([px - sn * (shift + span / 2), py + c * (shift + span / 2)])
            side2 = np.column_stack([px - sn * (shift - span / 2), py + c * (shift - span / 2)])
            poly = np.vstack([side1, side2[::-1]])
            vx, vy = self._to_vehicle(poly, x, y, yaw)
            keep = vx > cam.x + 0.5
            uv = cam.ground_to_image(np.column_stack([vx[keep], vy[keep]]))
            uv = uv[np.isfinite(uv).all(axis=1)]
            if len(uv) < 3:
                continue
            mask = np.zeros(img.shape[:2], np.uint8)
            cv2.fillPoly(mask, [np.round(uv).astype(np.int32)], 1)
            img[mask.astype(bool)] *= float(rng.uniform(0.35, 0.7))

    def _vehicles(self, img, n, s, lateral, x, y, yaw, rng) -> None:
        r = self.hdmap.route
        width = float(self.hdmap.lane_width[self.hdmap.index(s)])
        cars = sorted(((float(rng.uniform(7.0, 50.0)), int(rng.integers(-1, 2))) for _ in range(n)), reverse=True)
        for d, lane in cars:  # far to near: the nearer hides the farther
            i = self.hdmap.index(s + d)
            c, sn = math.cos(r.yaw[i]), math.sin(r.yaw[i])
            off = lateral + lane * width + float(rng.uniform(-0.3, 0.3))
            cx, cy = r.x[i] - sn * off, r.y[i] + c * off
            vx, vy = self._to_vehicle(np.array([[cx, cy]]), x, y, yaw)
            big = rng.random() < 0.25
            half, height = (1.25, 3.0) if big else (0.9, float(rng.uniform(1.4, 1.7)))
            corners = np.array([[vx[0], vy[0] + half, 0.0], [vx[0], vy[0] - half, 0.0],
                                [vx[0], vy[0] - half, height], [vx[0], vy[0] + half, height]])
            uv = self._project(corners)
            if not np.isfinite(uv).all():
                continue
            u0, u1 = int(uv[:, 0].min()), int(uv[:, 0].max())
            v_top, v_bot = int(uv[:, 1].min()), int(uv[:, 1].max())
            body = rng.uniform(20, 200, 3)
            cv2.rectangle(img, (u0, v_top), (u1, v_bot), tuple(float(c) for c in body), -1)
            hh = v_bot - v_top
            cv2.rectangle(img, (u0 + (u1 - u0) // 8, v_top + hh // 8), (u1 - (u1 - u0) // 8, v_top + hh // 2),
                          (40.0, 35.0, 30.0), -1)  # rear window
            lamp = max(1, (u1 - u0) // 10)
            for u in (u0 + lamp, u1 - 2 * lamp):
                cv2.rectangle(img, (u, v_top + hh // 2 + lamp), (u + lamp, v_top + hh // 2 + 2 * lamp),
                              (30.0, 30.0, 200.0), -1)  # tail lights
            cv2.rectangle(img, (u0, v_bot - max(1, hh // 12)), (u1, v_bot), (15.0, 15.0, 15.0), -1)  # shadow

    # --- labels ---
    def lanes(self, x: float, y: float, yaw: float, s: float, lateral: float) -> list[np.ndarray | None]:
        """CULane lanes 1..4 as pixel polylines from the bottom of the image up (None: absent)."""
        cam = self.camera
        out: list[np.ndarray | None] = [None] * 4
        step = ROW_STEP_590 * cam.height / IMAGE_HEIGHT
        for i, label in self._lines.labels_for(s, lateral).items():
            b = self.hdmap.boundaries[i]
            win = self._window(i, s)
            vx, vy = self._to_vehicle(b.points[win], x, y, yaw)
            paint = self._painted[i][win] & (vx > cam.x + 1.0)
            idx = np.flatnonzero(paint)
            if len(idx) < 2:
                continue
            gaps = np.flatnonzero(np.diff(b.s[win][idx]) > self.bridge)
            end = idx[gaps[0]] if len(gaps) else idx[-1]  # the first run of paint, bridged over dash gaps
            run = slice(idx[0], end + 1)
            uv = cam.ground_to_image(np.column_stack([vx[run], vy[run]]))
            ok = np.isfinite(uv).all(axis=1)
            uv = uv[ok]
            if len(uv) < 2:
                continue
            # keep the part that climbs the image monotonically (farther = higher)
            climb = np.concatenate([[True], np.diff(uv[:, 1]) < 0])
            stop = np.flatnonzero(~climb)
            if len(stop):
                uv = uv[: stop[0]]
            if len(uv) < 2:
                continue
            v_lo, v_hi = uv[-1, 1], min(uv[0, 1], cam.height - 1)
            rows = np.arange(cam.height - 1, v_lo, -step)
            rows = rows[rows <= v_hi]
            if len(rows) < 2:
                continue
            u = np.interp(rows, uv[::-1, 1], uv[::-1, 0])
            inside = (u >= 0) & (u <= cam.width - 1)
            if inside.sum() < 2:
                continue
            out[label - 1] = np.column_stack([u[inside], rows[inside]])
        return out

    def label_image(self, lanes: list[np.ndarray | None]) -> np.ndarray:
        return draw_lanes(lanes, self.camera.height, self.camera.width, self.label_width)


def draw_lanes(lanes: list[np.ndarray | None], height: int, width: int, thickness: int) -> np.ndarray:
    """The CULane label image of lanes 1..4 (polylines of pixel points)."""
    img = np.zeros((height, width), np.uint8)
    for k, pts in enumerate(lanes):
        if pts is not None and len(pts) >= 2:
            cv2.polylines(img, [np.round(pts).astype(np.int32)], False, k + 1, thickness)
    return img


class RgbCamera:
    """The simulator's camera for perception "enet": RGB frames of what the network sees of the
    vehicle's camera (``segmenter.network_camera``: its input window at 328 x 118 px; for the Ioniq
    the whole image at a fifth of its size), one look per run drawn from ``rng``, vehicles ahead with
    the occlusion probability of the fault model, and frame dropouts."""

    def __init__(self, hdmap: HDMap, faults, rng: np.random.Generator, vehicle=None):
        from hybridtrack.perception.segmenter import network_camera
        from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

        self.camera = network_camera(CameraModel.from_vehicle(vehicle or IONIQ_ELECTRIC_2020))
        self.renderer = RoadRenderer(self.camera, hdmap, texture_seed=int(rng.integers(1 << 30)))
        self.faults, self.rng = faults, rng
        day = Look.random(rng)
        self._looks = {False: dataclasses.replace(day, shadows=0, vehicles=0),
                       True: dataclasses.replace(Look.random(rng, tunnel=True), vehicles=0)}

    def render(self, t: float, x: float, y: float, yaw: float, s: float, lateral: float) -> LaneFrame:
        rng = self.rng
        if rng.random() < self.faults.dropout:
            return LaneFrame(stamp=t, labels=None, lines_visible=0)
        look = self._looks[self.renderer.in_tunnel(s)]
        if rng.random() < self.faults.occlusion:
            look = dataclasses.replace(look, vehicles=1)
        frame = self.renderer.render(x, y, yaw, s, lateral, look, rng)
        return LaneFrame(stamp=t, labels=None, lines_visible=sum(lane is not None for lane in frame.lanes),
                         image=frame.image)

"""Synthetic lane data: random roads for training, the built-in scenarios for the held-out test.

Training frames come from procedurally drawn roads (``random_scenario``: straights, arcs and
clothoids, one to three lanes each way, dashed, solid, faint and missing markings, tunnels), so
the nine built-in scenarios stay unseen: the test set renders them with other seeds. Each frame
is a random pose on the road (lateral offset and heading error), a random ``Look``, and the
CULane labels of ``RoadRenderer``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridtrack.maps.scenario import Scenario, _build, builtin_names, load_scenario
from hybridtrack.perception.render import Look, RenderedFrame, RoadRenderer
from hybridtrack.sensors.camera import CameraModel
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

RUN_OUT = 65.0  # [m] frames start this far before the route's end (the camera sees 60 m)


def random_scenario(rng: np.random.Generator, name: str = "random") -> Scenario:
    """A random road of 250-450 m in the scenario format (validated by the same loader): arcs of
    12-600 m, one to three lanes each way or a wide single lane, and stretches where the markings
    are worn, missing or of another type."""
    road, length = [], 0.0
    while length < 250.0:
        kind = rng.choice(["straight", "arc", "arc", "clothoid"])
        if kind == "straight":
            seg = {"type": "straight", "length": float(rng.uniform(30, 120))}
            length += seg["length"]
        elif kind == "arc":
            radius = float(rng.choice([rng.uniform(12, 25), rng.uniform(25, 80), rng.uniform(80, 600)],
                                      p=[0.2, 0.4, 0.4]))
            angle = float(min(rng.uniform(10, 70), math.degrees(120.0 / radius)))
            seg = {"type": "arc", "radius": radius, "angle_deg": angle, "turn": str(rng.choice(["left", "right"]))}
            length += radius * math.radians(angle)
        else:
            k = float(rng.uniform(0.002, 0.02)) * float(rng.choice([-1, 1]))
            seg = {"type": "clothoid", "length": 30.0, "curvature_start": 0.0, "curvature_end": k}
            road += [seg, {"type": "clothoid", "length": 30.0, "curvature_start": k, "curvature_end": 0.0}]
            length += 60.0
            continue
        road.append(seg)
    same = int(rng.integers(1, 4))
    opposing = int(rng.integers(0, 2)) if same < 3 else 0
    width = float(rng.uniform(3.0, 3.8))
    if rng.random() < 0.15:  # a wide single lane (a roundabout ring, a ramp)
        same, opposing, width = 1, 0, float(rng.uniform(4.5, 5.5))
    data = {
        "name": name,
        "origin": {"lat": 35.70, "lon": 128.45, "heading_deg": float(rng.uniform(0, 360))},
        "lanes": {"width": width, "same_direction": same, "opposing": opposing,
                  "ego": int(rng.integers(1, same + 1))},
        "road": road,
        "markings": [],
        "tags": [],
        "speed": [{"from": 0, "kmh": 40}],
    }
    for _ in range(int(rng.integers(0, 5))):  # worn, missing (junction mouths, intersections) or changed
        a = float(rng.uniform(0, length - 40))
        which = rng.choice(["left", "right", "lane", "all"], p=[0.2, 0.2, 0.2, 0.4])
        kind = rng.choice(["none", "faint", "solid", "dashed"], p=[0.35, 0.35, 0.15, 0.15])
        data["markings"].append({"from": a, "to": a + float(rng.uniform(10, 50)), "which": str(which),
                                 "type": str(kind)})
    if rng.random() < 0.3:
        a = float(rng.uniform(0, length / 2))
        data["tags"].append({"from": a, "to": a + float(rng.uniform(80, 200)), "tag": "tunnel"})
    return _build(data, f"random road ({name})")


@dataclass(frozen=True)
class FrameSpec:
    """Where a frame is taken: scene, station, pose error."""

    scene: str
    s: float  # [m]
    lateral: float  # [m] offset of the rear axle from the route (+ = left)
    heading: float  # [rad] yaw error against the route


def render_frames(camera: CameraModel, n: int, seed: int, scenes: str = "random", progress=None):
    """Yield (FrameSpec, RenderedFrame) for n frames.

    ``scenes``: "random" (a new random road every 25 frames: the training set) or "builtin" (the
    nine scenarios in turn: the held-out test set). ``seed`` drives everything.
    """
    rng = np.random.default_rng(seed)
    renderer, scenario = None, None
    names = builtin_names()
    for k in range(n):
        if scenes == "random" and k % 25 == 0:
            scenario = random_scenario(rng, f"random-{seed}-{k // 25}")
            renderer = RoadRenderer(camera, scenario.hdmap, texture_seed=int(rng.integers(1 << 30)))
        elif scenes == "builtin" and k % 20 == 0:
            scenario = load_scenario(names[(k // 20) % len(names)])
            renderer = RoadRenderer(camera, scenario.hdmap, texture_seed=int(rng.integers(1 << 30)))
        elif scenes not in ("random", "builtin"):
            raise ValueError(f"scenes must be 'random' or 'builtin', got {scenes!r}")
        m = scenario.hdmap
        s = float(rng.uniform(0.0, max(m.length - RUN_OUT, 1.0)))
        width = float(m.lane_width[m.index(s)])
        lateral = float(rng.uniform(-0.2, 0.2) * width)
        heading = float(rng.normal(0.0, math.radians(2.0)))
        i = m.index(s)
        r = m.route
        x = float(r.x[i] - lateral * math.sin(r.yaw[i]))
        y = float(r.y[i] + lateral * math.cos(r.yaw[i]))
        look = Look.random(rng, renderer.in_tunnel(s))
        frame = renderer.render(x, y, float(r.yaw[i]) + heading, s, lateral, look, rng)
        if progress is not None:
            progress()
        yield FrameSpec(scenario.name, s, lateral, heading), frame


def scaled_camera(width: int, height: int) -> CameraModel:
    """The vehicle's camera at another resolution (same field of view and mount)."""
    return CameraModel.from_vehicle(IONIQ_ELECTRIC_2020).resized(width, height)


def in_memory(camera: CameraModel, n: int, seed: int, scenes: str = "random", progress=None):
    """(images (n, H, W, 3) uint8, labels (n, H, W) uint8, present (n, 4) float32)."""
    h, w = camera.height, camera.width
    images = np.empty((n, h, w, 3), np.uint8)
    labels = np.empty((n, h, w), np.uint8)
    present = np.zeros((n, 4), np.float32)
    for k, (_, f) in enumerate(render_frames(camera, n, seed, scenes, progress)):
        images[k], labels[k] = f.image, f.labels
        present[k] = [lane is not None for lane in f.lanes]
    return images, labels, present


__all__ = ["FrameSpec", "RenderedFrame", "in_memory", "random_scenario", "render_frames", "scaled_camera"]

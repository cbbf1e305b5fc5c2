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

from hybridtrack.maps.scenario import Scenario, build_scenario, builtin_names, load_scenario
from hybridtrack.perception.render import Look, RenderedFrame, RoadRenderer
from hybridtrack.sensors.camera import CameraModel
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

RUN_OUT = 65.0  # [m] frames start this far before the route's end (the camera sees 60 m)


def random_scenario(rng: np.random.Generator, name: str = "random") -> Scenario:
    """A random road in the scenario format (validated by the same loader). Three families:

    - open road (70 %): 250-450 m of straights, arcs of 12-600 m and clothoids, one to three lanes
      each way or a wide single lane, and stretches where markings are worn, missing or changed;
    - roundabout (15 %): an entry curve, 120-300 deg of a 10-20 m ring with one wide lane whose
      markings are mostly worn, an exit curve; the mouths mostly unmarked;
    - junction box (15 %): a multi-lane road into an unmarked box, turned through (radius 10-25 m)
      or crossed straight, and out on the far road.

    None of them is a built-in scenario: the test set renders those."""
    family = rng.choice(["road", "roundabout", "box"], p=[0.7, 0.15, 0.15])
    data = {
        "name": name,
        "origin": {"lat": 35.70, "lon": 128.45, "heading_deg": float(rng.uniform(0, 360))},
        "markings": [],
        "layout": [],
        "tags": [],
        "speed": [{"from": 0, "kmh": 40}],
    }
    if family == "roundabout":
        _roundabout(rng, data)
    elif family == "box":
        _junction_box(rng, data)
    else:
        _open_road(rng, data)
    return build_scenario(data, f"random road ({name}, {family})")


def _lanes(rng: np.random.Generator, width: float, same: int, opposing: int) -> dict:
    """The scenario's lane layout, the ego lane drawn among the same-direction lanes."""
    return {"width": width, "same_direction": same, "opposing": opposing, "ego": int(rng.integers(1, same + 1))}


def _turn(rng: np.random.Generator) -> str:
    return str(rng.choice(["left", "right"]))


def _open_road(rng: np.random.Generator, data: dict) -> None:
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
            seg = {"type": "arc", "radius": radius, "angle_deg": angle, "turn": _turn(rng)}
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
    if rng.random() < 0.15:  # a wide single lane (a ramp)
        same, opposing, width = 1, 0, float(rng.uniform(4.5, 5.5))
    data["lanes"] = _lanes(rng, width, same, opposing)
    data["road"] = road
    for _ in range(int(rng.integers(0, 5))):  # worn, missing (junction mouths, intersections) or changed
        a = float(rng.uniform(0, length - 40))
        which = rng.choice(["left", "right", "lane", "all"], p=[0.2, 0.2, 0.2, 0.4])
        kind = rng.choice(["none", "faint", "solid", "dashed"], p=[0.35, 0.35, 0.15, 0.15])
        data["markings"].append({"from": a, "to": a + float(rng.uniform(10, 50)), "which": str(which),
                                 "type": str(kind)})
    if rng.random() < 0.3:
        a = float(rng.uniform(0, length / 2))
        data["tags"].append({"from": a, "to": a + float(rng.uniform(80, 200)), "tag": "tunnel"})


def _roundabout(rng: np.random.Generator, data: dict) -> None:
    ring = float(rng.uniform(10, 20))
    entry_r = float(rng.uniform(12, 25))
    side = _turn(rng)
    other = "left" if side == "right" else "right"
    entry_a, ring_a, exit_a = float(rng.uniform(30, 60)), float(rng.uniform(120, 300)), float(rng.uniform(30, 60))
    lead, tail = float(rng.uniform(30, 60)), float(rng.uniform(70, 100))
    data["road"] = [{"type": "straight", "length": lead},
                    {"type": "arc", "radius": entry_r, "angle_deg": entry_a, "turn": side},
                    {"type": "arc", "radius": ring, "angle_deg": ring_a, "turn": other},
                    {"type": "arc", "radius": entry_r, "angle_deg": exit_a, "turn": side},
                    {"type": "straight", "length": tail}]
    a = lead
    b = a + entry_r * math.radians(entry_a)
    c = b + ring * math.radians(ring_a)
    d = c + entry_r * math.radians(exit_a)
    width = float(rng.uniform(3.0, 3.6))
    data["lanes"] = {"width": width, "same_direction": 1, "opposing": int(rng.integers(0, 2)), "ego": 1}
    data["layout"].append({"from": a, "to": d, "width": float(rng.uniform(4.3, 5.8)), "same_direction": 1,
                           "opposing": 0, "ego": 1})
    mouth = ["none", "faint", "dashed"]
    data["markings"] += [
        {"from": a, "to": b, "which": "all", "type": str(rng.choice(mouth, p=[0.6, 0.3, 0.1]))},
        {"from": b, "to": c, "which": "all", "type": str(rng.choice(["faint", "solid", "dashed", "none"],
                                                                    p=[0.6, 0.2, 0.1, 0.1]))},
        {"from": c, "to": d, "which": "all", "type": str(rng.choice(mouth, p=[0.6, 0.3, 0.1]))},
    ]


def _junction_box(rng: np.random.Generator, data: dict) -> None:
    same, opposing = int(rng.integers(1, 3)), int(rng.integers(1, 3))
    width = float(rng.uniform(3.0, 3.6))
    lead, tail = float(rng.uniform(30, 60)), float(rng.uniform(70, 100))
    apron = float(rng.uniform(3, 10))
    if rng.random() < 0.7:
        radius, angle = float(rng.uniform(10, 25)), float(rng.uniform(60, 95))
        turn = {"type": "arc", "radius": radius, "angle_deg": angle, "turn": _turn(rng)}
        box = radius * math.radians(angle)
    else:
        box = float(rng.uniform(20, 40))
        turn = {"type": "straight", "length": box}
    data["lanes"] = _lanes(rng, width, same, opposing)
    data["road"] = [{"type": "straight", "length": lead}, {"type": "straight", "length": apron}, turn,
                    {"type": "straight", "length": apron}, {"type": "straight", "length": tail}]
    data["markings"].append({"from": lead, "to": lead + 2 * apron + box, "which": "all", "type": "none"})
    data["corridor"] = [{"from": lead, "to": lead + 2 * apron + box, "left": float(rng.uniform(3.5, 7.0)),
                         "right": float(rng.uniform(4.0, 7.0))}]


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
    if scenes not in ("random", "builtin"):
        raise ValueError(f"scenes must be 'random' or 'builtin', got {scenes!r}")
    rng = np.random.default_rng(seed)
    renderer, scenario = None, None
    names = builtin_names()
    every = 25 if scenes == "random" else 20  # frames per road
    for k in range(n):
        if k % every == 0:
            scenario = (random_scenario(rng, f"random-{seed}-{k // every}") if scenes == "random"
                        else load_scenario(names[(k // every) % len(names)]))
            renderer = RoadRenderer(camera, scenario.hdmap, texture_seed=int(rng.integers(1 << 30)))
        m = scenario.hdmap
        s = float(rng.uniform(0.0, max(m.length - RUN_OUT, 1.0)))
        lateral = float(rng.uniform(-0.2, 0.2) * float(m.lane_width[m.index(s)]))
        heading = float(rng.normal(0.0, math.radians(2.0)))
        x, y, path_yaw = m.pose_at(s, lateral)
        look = Look.random(rng, renderer.in_tunnel(s))
        frame = renderer.render(x, y, path_yaw + heading, s, lateral, look, rng)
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

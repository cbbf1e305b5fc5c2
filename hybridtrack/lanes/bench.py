"""``hybridtrack lanes bench``: time every stage of the lane pipeline on oracle frames.

Frames come from the built-in scenarios: poses spread along each route with a seeded small
lateral offset and heading error, rendered by the oracle segmentation with its fault models.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import cv2
import numpy as np

from hybridtrack.lanes.pipeline import LaneProcessor
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.sensors.camera import CameraFaults, CameraModel
from hybridtrack.sensors.oracle import OracleSegmenter
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

SCENES = ("straight", "slight_curve", "steep_curve", "junctions", "roundabout", "intersection", "tunnel", "circuit")
STAGES = ("ipm", "erosion", "extract", "fit_select", "path", "step", "validate")


def oracle_frames(n: int, seed: int = 0, faults: CameraFaults | None = None, scenes=SCENES):
    """Up to ``n`` oracle label images spread over the given scenes (dropped frames are skipped)."""
    rng = np.random.default_rng(seed)
    cam = CameraModel.from_vehicle(IONIQ_ELECTRIC_2020)
    per_scene = max(1, math.ceil(n / len(scenes)))
    out = []
    for name in scenes:
        hd = load_scenario(name).hdmap
        seg = OracleSegmenter(cam, hd, faults if faults is not None else CameraFaults(), rng)
        for s in np.linspace(5.0, hd.length - 35.0, per_scene):
            lat = rng.uniform(-0.4, 0.4)
            x, y, path_yaw = hd.pose_at(s, lat)
            yaw = path_yaw + rng.uniform(-0.03, 0.03)
            frame = seg.render(0.0, x, y, yaw, s, lat)
            if frame.labels is not None:
                out.append(frame.labels)
            if len(out) == n:
                return out
    return out


def run_lane_bench(frames: int = 300, seed: int = 0, progress: Callable[[int, int], None] | None = None) -> dict:
    """Per-stage times of the lane step on one core (OpenCV pinned to one thread meanwhile)."""
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        return _run(frames, seed, progress)
    finally:
        cv2.setNumThreads(threads)


def _run(frames: int, seed: int, progress) -> dict:
    images = oracle_frames(frames, seed)
    proc = LaneProcessor(CameraModel.from_vehicle(IONIQ_ELECTRIC_2020))
    for img in images[:10]:  # warm-up: first calls allocate
        proc.process(img)
    times = {k: [] for k in STAGES}
    paths = 0
    for k, img in enumerate(images):
        res = proc.process(img, timed=True)
        paths += res.path is not None
        for st in STAGES:
            times[st].append(res.timings[st])
        if progress:
            progress(k + 1, len(images))
    stages = {st: {"median_ms": float(np.median(v)), "p99_ms": float(np.percentile(v, 99))}
              for st, v in times.items()}
    return {"frames": len(images), "median_ms": stages["step"]["median_ms"], "p99_ms": stages["step"]["p99_ms"],
            "stages": stages, "frames_with_path": paths, "opencv_threads": 1,
            "note": "step = IPM + erosion + extraction + 12 fits + selection + path (input validation separate)"}

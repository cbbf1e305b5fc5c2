"""RMSE(steer), switches and the largest jump of hand-over variants of the hybrid observer.

    python tools/handover_variants.py [SEED ...]

Each variant is ``Hybrid`` with other ``HybridParams`` (dwell, blend, bumpless, lane debounce),
run against the same reference run per scene and seed; two processes. The table in
docs/observer.md comes from ``python tools/handover_variants.py 0``.
"""

from __future__ import annotations

import json
import sys
from multiprocessing import Pool

from hybridtrack.maps.scenario import load_scenario
from hybridtrack.metrics.metrics import summarize
from hybridtrack.observer.hybrid import IMPROVED, PAPER, Hybrid, HybridParams
from hybridtrack.sim import simulate
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

SCENES = ["junctions", "roundabout", "intersection", "circuit", "shuttle", "straight", "tunnel"]
VARIANTS = {
    "hybrid-paper": PAPER,
    "0 / 0.1 / no / 0": HybridParams(blend_time=0.1),
    "0 / 0.05 / no / 0": HybridParams(blend_time=0.05),
    "0 / 0.1 / yes / 0": HybridParams(blend_time=0.1, bumpless=True),
    "0.1 / 0.1 / no / 0": HybridParams(dwell=0.1, blend_time=0.1),
    "hybrid": IMPROVED,
}


def job(args):
    scene, seed = args
    sc = load_scenario(scene)
    ref = simulate(sc, "reference", seed)
    out = {}
    for name, params in VARIANTS.items():
        m = summarize(simulate(sc, Hybrid("hybrid", CAR, sc, params), seed), ref)
        out[name] = {"success": m["success"], "rmse_steer_deg": m["rmse_steer_deg"], "switches": m["switches"],
                     "max_switch_jump_deg": m.get("max_switch_jump_deg")}
    return scene, seed, out


def main() -> None:
    seeds = [int(a) for a in sys.argv[1:]] or [0]
    with Pool(2) as pool:
        for scene, seed, out in pool.imap_unordered(job, [(s, k) for s in SCENES for k in seeds]):
            print(scene, seed, json.dumps(out), flush=True)


if __name__ == "__main__":
    main()

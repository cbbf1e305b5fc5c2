"""What each part of the hybrid observer contributes: variants of ``hybrid`` without one part at a time.

    python tools/handover_variants.py [SEED ...]                 # the nine built-in scenes
    python tools/handover_variants.py --roads DIR [SEED ...]     # success on a folder of roads
    python tools/handover_variants.py --only "hybrid-paper,hybrid" ...   # some of the variants

Each variant is ``Hybrid`` with other ``HybridParams``, run against the same reference run per
scene and seed; two processes. On the built-in scenes it prints RMSE(steer), switches and the
largest jump; on a folder of roads, how many drives each variant completes. The ablation tables
in docs/observer.md come from ``python tools/handover_variants.py 0`` and
``python tools/handover_variants.py --roads TUNING_ROADS 0``; the comparison over seeds is the
bench's (``hybridtrack bench --tracker hybrid --tracker hybrid-paper --seeds 10``).
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from multiprocessing import Pool
from pathlib import Path

from hybridtrack.maps.scenario import load_scenario
from hybridtrack.metrics.metrics import summarize
from hybridtrack.observer.hybrid import IMPROVED, PAPER, Hybrid, HybridParams
from hybridtrack.sim import simulate
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

SCENES = ["straight", "slight_curve", "steep_curve", "junctions", "roundabout", "intersection", "tunnel", "circuit",
          "shuttle"]
VARIANTS = {  # hybrid and what it is without each of its parts
    "hybrid-paper": PAPER,
    "blend 0.1 s only": HybridParams(blend_time=0.1),
    "hybrid without anticipation": replace(IMPROVED, anticipate=0.0),
    "hybrid without the vision gate": replace(IMPROVED, vision_gate=False),
    "hybrid without bumpless restart": replace(IMPROVED, bumpless=False),
    "hybrid without foresight": replace(IMPROVED, foresee=False),
    "hybrid without dead reckoning": replace(IMPROVED, dead_reckoning=False),
    "hybrid without map agreement": replace(IMPROVED, map_agreement=0.0),
    "hybrid with the paper's Stanley": replace(IMPROVED, stanley="stanley-gps"),
    "hybrid without the fault checks": replace(IMPROVED, fix_check=False, minimal_risk_stop=False,
                                                      course_aiding=False, yaw_check=False, drift_aiding=False,
                                                      dr_agreement=False, edge_stop=0.0),
    "hybrid": IMPROVED,
}


def job(args):
    scene, seed = args
    sc = load_scenario(scene)
    ref = simulate(sc, "reference", seed)
    out = {}
    for name, params in VARIANTS.items():
        m = summarize(simulate(sc, Hybrid(CAR, sc.hdmap, params, "hybrid"), seed), ref)
        out[name] = {"success": m["success"], "rmse_steer_deg": m["rmse_steer_deg"], "switches": m["switches"],
                     "max_switch_jump_deg": m.get("max_switch_jump_deg")}
    return scene, seed, out


def main() -> None:
    args = sys.argv[1:]
    roads = None
    if args[:1] == ["--only"]:
        keep = args[1].split(",")
        for name in list(VARIANTS):  # (the pool's processes are forked after this)
            if name not in keep:
                del VARIANTS[name]
        args = args[2:]
    if args[:1] == ["--roads"]:
        roads, args = sorted(str(p) for p in Path(args[1]).glob("*.yaml")), args[2:]
    seeds = [int(a) for a in args] or [0]
    scenes = roads or SCENES
    results: dict = {}
    with Pool(2) as pool:
        for scene, seed, out in pool.imap_unordered(job, [(s, k) for s in scenes for k in seeds]):
            print(Path(scene).stem, seed, json.dumps(out), flush=True)
            for name, rec in out.items():
                results.setdefault((name, scene), []).append(rec)
    if roads:
        print(f"\ndrives completed of {len(roads) * len(seeds)} ({len(roads)} roads x seeds {seeds})\n")
        print("| variant | drives completed |\n|---|---|")
        for name in VARIANTS:
            ok = sum(r["success"] for scene in roads for r in results[(name, scene)])
            print(f"| {name} | {ok} |")
        return
    # the Markdown table: mean RMSE(steer) [deg] over the seeds (X: a run failed), switches, largest jump
    print(f"\nRMSE(steer) [deg], mean over seeds {seeds}; switches / largest jump [deg] below\n")
    print("| variant | " + " | ".join(SCENES) + " |")
    print("|---|" + "---|" * len(SCENES))
    for name in VARIANTS:
        cells = []
        for scene in SCENES:
            recs = results[(name, scene)]
            steer = [r["rmse_steer_deg"] for r in recs if r["success"]]
            cells.append("X" if len(steer) < len(recs) else f"{sum(steer) / len(steer):.4f}")
        print(f"| {name} | " + " | ".join(cells) + " |")
    for name in VARIANTS:
        cells = []
        for scene in SCENES:
            recs = results[(name, scene)]
            jumps = [r["max_switch_jump_deg"] for r in recs if r["max_switch_jump_deg"] is not None]
            cells.append(f"{max(r['switches'] for r in recs)} / " + (f"{max(jumps):.2f}" if jumps else "-"))
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

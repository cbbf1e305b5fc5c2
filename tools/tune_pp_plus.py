"""Repeatable tuning of ``pp-plus``'s look-ahead on generated roads nobody reports on (road seeds below 1000).

    python tools/tune_pp_plus.py TUNING_ROADS {gps,vision} [--every K] [--json out/tune_pp_plus.json]

TUNING_ROADS as for ``tools/tune_stanley_plus.py`` (docs/observer.md). ``gps``: ``pp-plus``
against ``pp-gps``; ``vision``: ``pp-plus-vision`` against ``pp-vision``. Each candidate of a grid
of the speed law (the paper's ld(v) or a preview time), the largest turn within the look-ahead
the shortest look-ahead and how fast it may move (the filter stays the paper
tracker's) and the paper's tracker drive every road with noise seed 0 against the reference driver
there; the candidate that completes the most drives wins, ties broken by the smallest mean
RMSE(steer) over the drives every candidate completes. Prints one row per candidate. The built-in
scenes are not used: they are what the result is reported on (docs/trackers.md).
"""

from __future__ import annotations

import json
from dataclasses import asdict
from functools import partial

from tune_stanley_plus import run_grid, tuning_args

from hybridtrack.trackers.pp_plus import LookaheadParams, PurePursuitPlusGps, PurePursuitPlusVision
from hybridtrack.trackers.pure_pursuit import PurePursuitGps, PurePursuitVision

GRIDS = {  # the last grid of each (docs/trackers.md has the ones before)
    "gps": [LookaheadParams(t_la=t, arc_max=a, ld_min=m) for t in (None, 1.6) for a in (0.35, 0.6, 0.9)
            for m in (5.0, 8.0)],
    "vision": [LookaheadParams(t_la=t, arc_max=a, ld_min=8.0, ld_rate=r) for t in (None, 1.6) for a in (0.35, 0.6)
               for r in (5.0, 20.0)],
}


def make(vehicle, hdmap, look, variant: str):
    if variant == "gps":
        return PurePursuitGps(vehicle, hdmap) if look is None else PurePursuitPlusGps(vehicle, hdmap, look=look)
    return PurePursuitVision(vehicle) if look is None else PurePursuitPlusVision(vehicle, look=look)


def main() -> None:
    args, files = tuning_args(__doc__, ["gps", "vision"])
    grid = GRIDS[args.variant]
    results = run_grid(files, partial(make, variant=args.variant), [None, *grid])  # [0]: the paper's tracker
    common = [r for r in results if all(ok for ok, _, _ in r)]

    def row(i: int, params) -> dict:
        steer = sum(r[i][1] for r in common) / len(common) if common else float("nan")
        return {"params": params, "completed": sum(r[i][0] for r in results), "mean_rmse_steer_deg_common": steer}

    paper = row(0, "pp-gps" if args.variant == "gps" else "pp-vision")
    rows = [row(i, asdict(p)) for i, p in enumerate(grid, start=1)]
    best = max(range(len(grid)), key=lambda i: (rows[i]["completed"], -rows[i]["mean_rmse_steer_deg_common"]))
    print(f"{len(files)} roads, {len(common)} completed by every candidate and {paper['params']}")
    print("| preview t_la [s] | arc_max [rad] | ld_min [m] | ld_rate [m/s] | drives completed | mean RMSE(steer) "
          "where all complete [deg] |")
    print("|---|---|---|---|---|---|")
    print(f"| {paper['params']} | | | | {paper['completed']} | {paper['mean_rmse_steer_deg_common']:.4f} |")
    for i, r in enumerate(rows):
        p, mark = r["params"], "**" if i == best else ""
        print(f"| {mark}{p['t_la'] or 'ld(v)'}{mark} | {p['arc_max']} | {p['ld_min']} | {p['ld_rate']} | "
              f"{r['completed']} | {r['mean_rmse_steer_deg_common']:.4f} |")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"roads": files, "paper": paper, "rows": rows, "best": rows[best]}, indent=1))


if __name__ == "__main__":
    main()

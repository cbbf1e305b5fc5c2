"""Repeatable tuning of ``stanley-plus`` on generated roads nobody reports on (road seeds below 1000).

    python tools/tune_stanley_plus.py TUNING_ROADS {gains,preview,gains-with-preview,lateral,swing,rtk,damping}
        [--every K]
        [--json PATH]

TUNING_ROADS: a folder of generated roads (docs/observer.md: ``roads generate --seed 0`` with
``--n 60`` mixed, ``--n 30`` urban and ``--n 30`` rural); ``--every K`` takes every K-th file.
Each candidate of a small grid around the physical defaults drives every road with noise seed 0
against the reference driver there; the candidate that completes the most drives wins, ties
broken by the smallest mean RMSE(steer) over the drives every candidate completes. Prints one
row per candidate. The built-in scenes are not used: they are what the result is reported on
(docs/trackers.md).

Two stages: ``gains`` (the prediction time, the yaw-rate damping, the cross-track gain), then
``preview`` with those gains (the kinematic feedforward's preview time and averaging window);
``gains-with-preview`` checks the first stage again with the preview on. ``lateral`` weighs issue
16's targets as they are set, against ``stanley-gps`` where it completes: it drives ``stanley-gps``
too, and among the candidates that complete the most of the drives ``stanley-gps`` completes, those
whose mean RMSE lateral over the drives every candidate and ``stanley-gps`` complete is within 1.1
x ``stanley-gps``'s are kept, and among them the lowest RMSE(steer) there wins (the one closest to
that bound where none is within it). ``swing`` tries the preview that shrinks to the swing ahead
(``StanleyPlusParams.swing_preview``) against the fixed one, each with the preview at most 0.35
or 0.5 s. ``rtk`` tries a stiffer cross-track gain while the fix is RTK fixed
(``StanleyPlusParams.k_rtk``; ``k`` otherwise; every drive of ``stanley-plus`` that fails on the
tuning roads fails with the fix not RTK fixed in the 3 s before), each without and with the
softening at walking pace (``walking_gain``). ``damping`` tries the heading error's weight that holds
the lateral loop's damping ratio at speed (``StanleyPlusParams.damping``, None: Hoffmann's weight 1),
on the defaults (picked by ``lateral``'s rule, issue 16's bound) and on ``ONE_GAIN`` (the hybrid's
Stanley row: the most drives, then the smallest RMSE(steer)). The stages before it tune the one gain k on
``ONE_GAIN`` (no ``k_rtk``, no ``walking_gain``), as they were run.
"""

from __future__ import annotations

import argparse
import json
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace
from functools import partial
from pathlib import Path

from hybridtrack.maps.scenario import load_scenario
from hybridtrack.metrics import summarize
from hybridtrack.sim import simulate
from hybridtrack.trackers.stanley import StanleyGps
from hybridtrack.trackers.stanley_plus import ONE_GAIN, StanleyPlusGps, StanleyPlusParams
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

GAINS = ("delay", "k_yaw", "k")
PREVIEW = ("preview", "window")
LATERAL = ("k", "k_yaw")
SWING = ("swing_preview", "preview")
RTK = ("k_rtk", "walking_gain")
DAMPING = ("k_rtk", "damping")
LATERAL_BOUND = 1.1  # issue 16: RMSE lateral at most 1.1 x stanley-gps's


def _one(**change) -> StanleyPlusParams:
    """The stages before ``rtk`` tune the one gain k (the hybrid's row still runs on it): ONE_GAIN changed,
    without the damping, as they were run."""
    return replace(ONE_GAIN, **{"damping": None, **change})


def _gains(preview: float | None) -> list[StanleyPlusParams]:
    return [_one(delay=d, k_yaw=ky, k=k, preview=preview) for d in (0.0, 0.065, 0.13)
            for ky in (0.0, 0.05) for k in (0.3, 0.5, 0.7)]


GRIDS = {  # stage: (its candidates, the columns that tell them apart)
    "gains": (_gains(None), GAINS),
    "preview": ([_one(preview=None)] + [_one(preview=pv, window=w) for pv in (0.25, 0.3, 0.35) for w in (0.2, 0.35)],
                PREVIEW),
    "gains-with-preview": (_gains(ONE_GAIN.preview), GAINS),  # the gains again, the preview on
    "lateral": ([_one(k=k, k_yaw=ky) for k in (0.3, 0.5, 0.7, 1.0) for ky in (0.05, 0.1)], LATERAL),
    "swing": ([_one(swing_preview=sw, preview=pv) for sw in (False, True) for pv in (0.35, 0.5)], SWING),
    "rtk": ([StanleyPlusParams(k_rtk=k, walking_gain=w, damping=None) for w in (None, 0.19)
             for k in (None, 0.5, 0.7, 1.0)], RTK),
    "damping": ([replace(base, damping=z) for base in (StanleyPlusParams(damping=None), ONE_GAIN)
                 for z in (None, 0.5, 0.7, 1.0)], DAMPING),
}


def drives(path: str, make, grid) -> list[tuple[bool, float | None, float | None]]:
    """(success, RMSE(steer) [deg], RMSE lateral [m]) of ``make(CAR, hdmap, params)`` for each
    params of ``grid`` on one road, against the reference driver there (noise seed 0)."""
    sc = load_scenario(path)
    ref = simulate(sc, "reference", 0)
    out = []
    for params in grid:
        m = summarize(simulate(sc, make(CAR, sc.hdmap, params), 0), ref)
        out.append((bool(m["success"]), m["rmse_steer_deg"], m["rmse_lateral_m"]))
    return out


def run_grid(files: list[str], make, grid) -> list[list[tuple[bool, float | None, float | None]]]:
    """``drives`` on every file, two roads at a time."""
    with ProcessPoolExecutor(2) as pool:
        return list(pool.map(partial(drives, make=make, grid=grid), files))


def tuning_args(doc: str, variants: list[str] | None = None) -> tuple[argparse.Namespace, list[str]]:
    """The tuning tools' command line (TUNING_ROADS [VARIANT] [--every K] [--json PATH]) and the
    road files it names, every K-th in name order."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("roads", type=Path)
    if variants:
        ap.add_argument("variant", choices=variants)
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    return args, sorted(str(p) for p in args.roads.glob("*.yaml"))[:: max(1, args.every)]


def make(vehicle, hdmap, params: StanleyPlusParams | None):
    return StanleyGps(vehicle, hdmap) if params is None else StanleyPlusGps(vehicle, hdmap, params)


def main() -> None:
    args, files = tuning_args(__doc__, list(GRIDS))
    grid, columns = GRIDS[args.variant]
    lateral = args.variant in ("lateral", "damping")  # stages that weigh issue 16's lateral bound
    driven = grid + [None] if lateral else grid  # None: stanley-gps, the lateral bound's yardstick
    results = run_grid(files, make, driven)
    common = [r for r in results if all(ok for ok, _, _ in r)]
    rows = []
    for i, params in enumerate(driven):
        steer, lat = (sum(r[i][k] for r in common) / len(common) if common else float("nan") for k in (1, 2))
        rows.append({"params": asdict(params) if params else "stanley-gps", "completed": sum(r[i][0] for r in results),
                     "completed_of_stanley": sum(r[i][0] and r[-1][0] for r in results) if lateral else None,
                     "mean_rmse_steer_deg_common": steer, "mean_rmse_lateral_m_common": lat})
    base = rows.pop() if lateral else None
    bound = LATERAL_BOUND * base["mean_rmse_lateral_m_common"] if lateral else math.nan

    def by_lateral(i: int):  # issue 16's rule: stanley-gps's drives, within the bound, then the smoothest
        r = rows[i]
        return (r["completed_of_stanley"], r["mean_rmse_lateral_m_common"] <= bound,
                -max(r["mean_rmse_lateral_m_common"], bound), -r["mean_rmse_steer_deg_common"])

    def by_drives(i: int):  # the most drives, then the smoothest
        return rows[i]["completed"], -rows[i]["mean_rmse_steer_deg_common"]

    order = range(len(grid))
    if args.variant == "damping":  # within each base: stanley-plus's by issue 16's rule, the hybrid's row's by drives
        picks = {max((i for i in order if rows[i]["params"]["k_rtk"] is not None), key=by_lateral),
                 max((i for i in order if rows[i]["params"]["k_rtk"] is None), key=by_drives)}
    else:
        picks = {max(order, key=by_lateral if lateral else by_drives)}
    best = min(picks)
    print(f"{len(files)} roads, {len(common)} completed by every candidate" + (" and stanley-gps" if lateral else ""))
    done = "drives completed" + (" (of stanley-gps's)" if lateral else "")
    print("| " + " | ".join(columns) + f" | {done} | mean RMSE(steer) where all complete [deg] "
          "| mean RMSE lateral there [m] |")
    print("|---" * (len(columns) + 3) + "|")
    if lateral:
        print(f"| stanley-gps{' |' * len(columns)} {base['completed']} | {base['mean_rmse_steer_deg_common']:.4f} "
              f"| {base['mean_rmse_lateral_m_common']:.4f} (bound {bound:.4f}) |")
    for i, row in enumerate(rows):
        p = row["params"]
        mark = "**" if i in picks else ""
        cells = [f"{mark}{p[columns[0]]}{mark}"] + [str(p[c]) for c in columns[1:]]
        of = f" ({row['completed_of_stanley']})" if lateral else ""
        print(f"| {' | '.join(cells)} | {row['completed']}{of} | {row['mean_rmse_steer_deg_common']:.4f} "
              f"| {row['mean_rmse_lateral_m_common']:.4f} |")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"roads": files, "rows": rows, "best": rows[best]}, indent=1))


if __name__ == "__main__":
    main()

"""Repeatable tuning of ``mpc-gps``'s weights on generated roads nobody reports on (road seeds below 1000).

    python tools/tune_mpc.py TUNING_ROADS [--every K] [--json out/tune_mpc.json]

TUNING_ROADS as for ``tools/tune_stanley_plus.py`` (docs/observer.md). Each candidate of a grid
around Autoware's default weights (lateral error, lateral jerk, heading error) and the paper's
``stanley-gps`` drive every road with noise seed 0 against the reference driver there. The MPC is
to complete every drive ``stanley-gps`` completes, with an RMSE lateral and an RMSE(steer) at or
below ``stanley-gps``'s on each (issue 16), so on the drives ``stanley-gps`` completes the winner
is the candidate that completes them all and beats ``stanley-gps`` on both figures on the most of
them; ties by the smallest mean RMSE(steer) there. Prints one row per candidate (the drives it
completes of all, too); the built-in scenes are not used (docs/trackers.md reports on them).
"""

from __future__ import annotations

import json
from dataclasses import asdict

from tune_stanley_plus import run_grid, tuning_args

from hybridtrack.trackers.mpc import MpcGps, MpcParams
from hybridtrack.trackers.stanley import StanleyGps

GRID = [MpcParams(q_y=qy, r_jerk=rj, q_psi=qp) for qy in (1.0, 3.0, 10.0) for rj in (0.001, 0.003, 0.01)
        for qp in (1.0, 3.0)]


def make(vehicle, hdmap, params):
    return StanleyGps(vehicle, hdmap) if params is None else MpcGps(vehicle, hdmap, params)


def main() -> None:
    args, files = tuning_args(__doc__)
    results = run_grid(files, make, [None, *GRID])  # [0]: stanley-gps
    theirs = [r for r in results if r[0][0]]  # the drives stanley-gps completes
    rows = []
    for i, p in enumerate(GRID, start=1):
        done = [r for r in theirs if r[i][0]]
        beats = sum(r[i][1] <= r[0][1] and r[i][2] <= r[0][2] for r in done)
        steer = sum(r[i][1] for r in done) / len(done) if done else float("nan")
        lateral = sum(r[i][2] for r in done) / len(done) if done else float("nan")
        rows.append({"params": asdict(p), "completed": sum(r[i][0] for r in results), "completed_of_stanley":
                     len(done), "beats_stanley": beats, "mean_rmse_steer_deg": steer, "mean_rmse_lateral_m": lateral})
    base = {"completed": len(theirs), "mean_rmse_steer_deg": sum(r[0][1] for r in theirs) / max(len(theirs), 1),
            "mean_rmse_lateral_m": sum(r[0][2] for r in theirs) / max(len(theirs), 1)}
    best = max(range(len(GRID)), key=lambda i: (rows[i]["completed_of_stanley"], rows[i]["beats_stanley"],
                                                 -rows[i]["mean_rmse_steer_deg"]))
    print(f"{len(files)} roads; stanley-gps completes {len(theirs)}: the figures are over those")
    print("| q_y [1/m^2] | r_jerk [s^6/m^2] | q_psi [s^2/m^2] | drives completed (of stanley-gps's) | "
          "better than stanley-gps in both | mean RMSE(steer) [deg] | mean RMSE lateral [m] |")
    print("|---|---|---|---|---|---|---|")
    print(f"| stanley-gps | | | {base['completed']} | | {base['mean_rmse_steer_deg']:.4f} | "
          f"{base['mean_rmse_lateral_m']:.4f} |")
    for i, row in enumerate(rows):
        p, mark = row["params"], "**" if i == best else ""
        print(f"| {mark}{p['q_y']}{mark} | {p['r_jerk']} | {p['q_psi']} | {row['completed']} "
              f"({row['completed_of_stanley']}) | {row['beats_stanley']} | {row['mean_rmse_steer_deg']:.4f} | "
              f"{row['mean_rmse_lateral_m']:.4f} |")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"roads": files, "results": results, "stanley-gps": base, "rows": rows,
                                         "best": rows[best]}, indent=1))


if __name__ == "__main__":
    main()

"""Solve time of ``mpc-gps``'s QP, and of its whole command, on one core.

    python tools/mpc_times.py [SCENARIO ...]   (default: the six built-in scenes stanley-gps completes)

For each scene the observations of one closed-loop run of ``mpc-gps`` (seed 0) are recorded; then a
fresh ``mpc-gps`` is driven through them three times in this process, on one BLAS thread, and every
cycle's OSQP solve (its own ``run_time``: the update of P, q and the bounds is not in it) and whole
command (map match, condensing, solve) are timed. Prints median and p99 per scene and over all,
and the OSQP statuses met.
"""

from __future__ import annotations

import collections
import sys
import time

import numpy as np
from step_times import observations
from threadpoolctl import threadpool_limits

from hybridtrack.maps.scenario import load_scenario
from hybridtrack.trackers.mpc import MpcGps
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

SCENES = ("straight", "slight_curve", "steep_curve", "junctions", "roundabout", "intersection")


def times(scene: str) -> tuple[list[float], list[float], collections.Counter]:
    sc = load_scenario(scene)
    obs = observations(sc, "mpc-gps")
    solve, whole, status = [], [], collections.Counter()
    for _ in range(3):
        trk = MpcGps(CAR, sc.hdmap)
        for o in obs:
            t0 = time.perf_counter()
            trk.command(o)
            whole.append(time.perf_counter() - t0)
            solve.append(trk.last_solve[1])
            status[trk.last_solve[0]] += 1
    return solve, whole, status


def main() -> None:
    scenes = sys.argv[1:] or SCENES
    print("| scene | cycles | OSQP solve median / p99 [ms] | whole command median / p99 [ms] |")
    print("|---|---|---|---|")
    every_solve, every_whole, statuses = [], [], collections.Counter()
    with threadpool_limits(1):
        for scene in scenes:
            solve, whole, status = times(scene)
            every_solve += solve
            every_whole += whole
            statuses += status
            print(f"| {scene} | {len(solve)} | {np.median(solve) * 1e3:.3f} / {np.percentile(solve, 99) * 1e3:.3f} | "
                  f"{np.median(whole) * 1e3:.3f} / {np.percentile(whole, 99) * 1e3:.3f} |", flush=True)
    print(f"| all | {len(every_solve)} | {np.median(every_solve) * 1e3:.3f} / "
          f"{np.percentile(every_solve, 99) * 1e3:.3f} | {np.median(every_whole) * 1e3:.3f} / "
          f"{np.percentile(every_whole, 99) * 1e3:.3f} |")
    print("OSQP statuses:", dict(statuses))


if __name__ == "__main__":
    main()

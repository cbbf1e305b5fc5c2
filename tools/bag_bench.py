"""Recording and replay speed: a drive with and without its bag, and the bag replayed.

    python tools/bag_bench.py [--scenario S]... [--tracker T] [--repeat N]

Prints, per scenario: the drive's wall time without and with recording (and the ratio), the
bag's size and message count, and the replay's wall time against the drive's simulated time;
each time the shortest of N runs (default 3; plain and recorded drives alternate), as a shared
machine's noise only ever adds. The drives run on one BLAS thread, as ``hybridtrack sim``,
``bench`` and ``campaign`` drive them (docs/scale.md).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

from hybridtrack.bags import recording
from hybridtrack.bags.replay import replay
from hybridtrack.sim import simulate


def main() -> None:
    with threadpool_limits(limits=1):
        _main()


def _main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", action="append", help="default: straight, roundabout, tunnel")
    ap.add_argument("--tracker", default="hybrid")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    simulate("straight", args.tracker, 0)  # compiled kernels and the foresight's cache warm
    print(f"{'scenario':28s} {'drive [s]':>9s} {'plain [s]':>9s} {'recorded [s]':>12s} {'cost':>6s} "
          f"{'messages':>8s} {'MiB':>6s} {'replay [s]':>10s} {'x real time':>11s}")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.scenario or ["straight", "roundabout", "tunnel"]:
            plain = recorded = replayed = float("inf")
            for _ in range(max(1, args.repeat)):
                t0 = time.perf_counter()
                res = simulate(name, args.tracker, 0)
                plain = min(plain, time.perf_counter() - t0)
                taps = recording(tmp, name, args.tracker, 0)
                t0 = time.perf_counter()
                simulate(name, args.tracker, 0, taps=taps)
                recorded = min(recorded, time.perf_counter() - t0)
                bag = taps[0].path
                t0 = time.perf_counter()
                replay(bag, [args.tracker])
                replayed = min(replayed, time.perf_counter() - t0)
            size = sum(f.stat().st_size for f in Path(bag).iterdir()) / 2**20
            drive = float(res.t[-1])
            print(f"{name:28s} {drive:9.1f} {plain:9.2f} {recorded:12.2f} {recorded / plain - 1:+6.0%} "
                  f"{taps[0].count:8d} {size:6.1f} {replayed:10.2f} {drive / replayed:11.1f}")


if __name__ == "__main__":
    main()

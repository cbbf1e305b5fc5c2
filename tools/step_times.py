"""Compute time of one command of each tracker, and the observer's own share of a hybrid cycle.

    python tools/step_times.py [SCENARIO]

The observations of one closed-loop run (default slight_curve, seed 0) are recorded, then every
tracker is timed on them in this one process (median of three passes). For ``hybrid`` the time
spent inside its three trackers is subtracted: what is left is the observer's overhead. These
are the figures of the README's performance section; ``hybridtrack bench`` reports
``step_time_us_median`` too, measured inside the closed loop with two processes sharing the cores.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from hybridtrack.maps.scenario import load_scenario
from hybridtrack.sim import simulate
from hybridtrack.trackers import make_tracker
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR


class Recorder:
    """Drives with a tracker and keeps every observation it was given."""

    def __init__(self, inner):
        self.inner, self.name, self.rate_hz, self.needs = inner, inner.name, inner.rate_hz, inner.needs
        self.seen = []

    def reset(self, steer=0.0):
        self.inner.reset(steer)

    def command(self, obs):
        self.seen.append(obs)
        return self.inner.command(obs)


def observations(scenario, tracker: str):
    rec = Recorder(make_tracker(tracker, CAR, scenario.hdmap))
    simulate(scenario, rec, 0)
    return [o for o in rec.seen if o.t > 1.0 and (o.lanes is not None or "camera" not in rec.needs)]


def median_us(tracker, obs) -> float:
    times = []
    for _ in range(3):
        tracker.reset()
        for o in obs:
            t0 = time.perf_counter()
            tracker.command(o)
            times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e6)


def main() -> None:
    sc = load_scenario(sys.argv[1] if len(sys.argv) > 1 else "slight_curve")
    obs = observations(sc, "hybrid")  # has camera, GNSS and IMU data in every cycle
    for name in ("pp-vision", "pp-gps", "stanley-gps", "stanley-plus", "pp-plus-vision", "pp-plus", "mpc-gps"):
        print(f"{name:14s} {median_us(make_tracker(name, CAR, sc.hdmap), obs):6.1f} us (median per command)")
    hybrid = make_tracker("hybrid", CAR, sc.hdmap)
    inside = [0.0]
    for trk in hybrid.trackers.values():
        inner = trk.command

        def timed(o, inner=inner):
            t0 = time.perf_counter()
            try:
                return inner(o)
            finally:
                inside[0] += time.perf_counter() - t0

        trk.command = timed
    totals, own = [], []
    for _ in range(3):
        hybrid.reset()
        for o in obs:
            inside[0] = 0.0
            t0 = time.perf_counter()
            hybrid.command(o)
            total = time.perf_counter() - t0
            totals.append(total)
            own.append(total - inside[0])
    print(f"{'hybrid':12s} {np.median(totals) * 1e6:6.1f} us per cycle, of which the observer itself "
          f"{np.median(own) * 1e6:.1f} us (median)")


if __name__ == "__main__":
    main()

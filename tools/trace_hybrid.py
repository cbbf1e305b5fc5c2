"""Trace ``hybrid`` on one road, cycle by cycle, against the true state: how its failures were found.

    python tools/trace_hybrid.py ROAD.yaml [NOISE_SEED] [UNTIL_S]

Runs ``hybrid`` on the road and prints, every 0.5 s over the 10 s before the end of the drive (or
before UNTIL_S): station, true lateral offset, speed, GGA quality, the tracker in control, the
three signals of Table 3, dead reckoning's source, trust and sigma, its pose's error against the
truth (across the road [m], heading [deg]), the command, each tracker's forecast fail distance
[m], and the reason. Uses the simulator's result for the truth; the observer never sees it.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from hybridtrack.errors import HybridtrackError
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.observer.hybrid import IMPROVED, Hybrid
from hybridtrack.sim import simulate
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR


class Traced(Hybrid):
    """``hybrid`` that logs its internals every cycle."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.log: list[dict] = []

    def command(self, obs):
        cmd = super().command(obs)
        dr, pose = self.dr, None
        if dr is not None and dr.z is not None:
            try:
                pose = dr.best_guess(obs)
            except HybridtrackError:
                pose = None
        s = self.station
        fail = {n: (self.preview.fail_distance(n, s, self.p.room_min) if self.preview and s is not None else None)
                for n in self.trackers}
        self.log.append({"t": obs.t, "active": self.active, "signals": self.signals, "steer": cmd.steer,
                         "reason": cmd.reason, "fail": fail, "pose": pose,
                         "source": dr.source if dr else None, "trusted": dr.trusted if dr else None,
                         "sigma": dr.sigma if dr is not None and dr.z is not None else None})
        return cmd


def main(argv: list[str]) -> None:
    if not argv:
        raise SystemExit(__doc__)
    sc = load_scenario(argv[0])
    seed = int(argv[1]) if len(argv) > 1 else 0
    hybrid = Traced(CAR, sc.hdmap, IMPROVED)
    res = simulate(sc, hybrid, seed)
    print("success", res.success, res.failure_reason or "")
    until = float(argv[2]) if len(argv) > 2 else float(res.t[-1])
    for e in hybrid.log:
        if not until - 10.0 <= e["t"] <= until + 0.5 or round(e["t"] * 20) % 10:
            continue
        i = min(int(np.searchsorted(res.t, e["t"])), len(res.t) - 1)
        err = "-"
        if e["pose"] is not None:
            ex, ey, yaw = e["pose"].x - res.x[i], e["pose"].y - res.y[i], res.path_yaw[i]
            across, heading = -math.sin(yaw) * ex + math.cos(yaw) * ey, math.degrees(e["pose"].yaw - res.yaw[i])
            err = f"{across:+.2f} m {heading:+.2f} deg"
        steer = "-" if e["steer"] is None else f"{math.degrees(e['steer']):+.1f}"
        fail = " ".join(f"{n}={v:.0f}" for n, v in e["fail"].items() if v is not None)
        sigma = "-" if e["sigma"] is None else f"{e['sigma']:.3f}"
        print(f"{e['t']:6.2f} s={res.s[i]:7.1f} lat={res.lateral[i]:+.2f} v={res.v[i]:4.1f} gq={res.gnss_quality[i]} "
              f"{e['active']} signals={e['signals']} dr={e['source']} trusted={e['trusted']} sigma={sigma} "
              f"err={err} steer={steer} fail[m]: {fail} | {e['reason']}")


if __name__ == "__main__":
    main(sys.argv[1:])

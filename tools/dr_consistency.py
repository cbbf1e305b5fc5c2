"""How honest dead reckoning's uncertainty is: its error across the road against its own sigma.

    python tools/dr_consistency.py ROADS_DIR [SEED]

The filter runs as a passive observer of the reference driver's drives (true state drives; the
filter sees what the hybrid would: the GNSS fixes, the IMU, the lane pipeline's offsets, and the
same reliability flags), once per parameter set below. At every cycle where it dead-reckons and
trusts itself, the error of its pose across the road is compared with its sigma. A consistent
filter is beyond 2 sigma in about 5 % of the cycles and beyond 3 sigma in 0.3 %.
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from hybridtrack.errors import HybridtrackError
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.observer import gps_reliable, lane_reliable
from hybridtrack.sim import simulate
from hybridtrack.trackers import DeadReckoning, DeadReckoningParams, make_tracker
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

NOW = DeadReckoningParams()
VARIANTS = {
    "current": NOW,
    "bias walk 0.1 deg/sqrt(s)": replace(NOW, bias_walk=math.radians(0.1)),
    "bias walk 0.1, vision 0.3 m": replace(NOW, bias_walk=math.radians(0.1), vision_sigma=0.3),
}


class Observer:
    """Drives as the reference does and feeds every variant's filter with the same observations."""

    def __init__(self, hdmap):
        self.ref = make_tracker("reference", CAR, hdmap)
        self.name, self.rate_hz, self.needs = "dr-observer", 20.0, frozenset({"truth", "gnss", "imu", "camera"})
        self.hd = hdmap
        self.filters = {n: DeadReckoning(hdmap, CAR.gnss_x, hdmap.utm_zone, CAR.rear_slip_gain, params=p)
                        for n, p in VARIANTS.items()}
        self.rows = {n: [] for n in VARIANTS}

    def reset(self, steer=0.0):
        self.ref.reset(steer)
        for f in self.filters.values():
            f.reset()

    def command(self, obs):
        gps_ok, eq7, truth = gps_reliable(obs.gnss, obs.t), lane_reliable(obs.lanes), obs.truth
        for name, f in self.filters.items():
            f.update(obs, gps_ok, eq7)
            if f.source != "dead reckoning":
                continue
            try:
                pose = f.pose(obs)  # (not trusted: ObservationError)
            except HybridtrackError:
                continue
            yaw = float(self.hd.route.yaw[self.hd.index(f.s)])
            err = -math.sin(yaw) * (pose.x - truth.x) + math.cos(yaw) * (pose.y - truth.y)
            self.rows[name].append((err, f.sigma))
        return self.ref.command(obs)


def job(args):
    path, seed = args
    sc = load_scenario(path)
    observer = Observer(sc.hdmap)
    simulate(sc, observer, seed)
    return {n: np.array(r, dtype=float).reshape(-1, 2) for n, r in observer.rows.items()}


def main() -> None:
    roads = sorted(str(p) for p in Path(sys.argv[1]).glob("*.yaml"))
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 0
    with Pool(2) as pool:
        out = pool.map(job, [(r, seed) for r in roads])
    print(f"{len(roads)} roads, noise seed {seed}: error across the road while dead reckoning (trusted)\n")
    print("| parameters | cycles | RMS [m] | 99th percentile [m] | beyond 0.3 m | beyond 2 sigma | beyond 3 sigma |")
    print("|---|---|---|---|---|---|---|")
    for name in VARIANTS:
        a = np.vstack([o[name] for o in out])
        e, s = a[:, 0], a[:, 1]
        print(f"| {name} | {len(e)} | {math.sqrt(float(np.mean(e**2))):.3f} | {np.percentile(np.abs(e), 99):.2f} | "
              f"{np.mean(np.abs(e) > 0.3):.1%} | {np.mean(np.abs(e) > 2 * s):.1%} | {np.mean(np.abs(e) > 3 * s):.1%} |")


if __name__ == "__main__":
    main()

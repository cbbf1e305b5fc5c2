"""A second, independent road generator: roads drawn with other constructions and distributions
than ``hybridtrack roads generate``, to check that what was tuned on that generator's roads holds
on roads it never drew (issue 12: "judged on roads drawn by another generator").

It shares nothing with ``hybridtrack.roads`` but the scenario format and the drivability check:

- geometry: a chain of clothoids only, the curvature a piecewise-linear random walk (each piece
  10-90 m, its end curvature drawn afresh: a third of the time back to zero, else a radius
  log-uniform in 18-600 m of either sign), so curvature changes continuously and curves have no
  constant-radius part (the main generator's curves are clothoid-arc-clothoid);
- speed: from the largest curvature over the next braking distance (not a fixed lead time), a
  lateral-acceleration budget per road uniform in 1.6-2.8 m/s^2, in 5 km/h steps, capped 30-90 km/h;
- lanes: width 2.8-3.9 m, 1-2 lanes in our direction, 0-1 opposing, any ego lane;
- GNSS: outages anywhere (also across curves), 40-400 m, quality 1, 2 or 5 (no tunnel tag on
  half of them: a cutting or a forest), drift 0.05-0.6 m/s;
- markings: a line missing over 8-40 m anywhere (curves included; tagged junction), faint paint
  over 30-300 m on one or both lines;
- bank of 1-6 deg (raised on the outside of the curvature there) over 50-250 m stretches, 0.3 per km.

    python tools/other_roads.py --n 100 --seed 0 --out /tmp/other
    hybridtrack campaign /tmp/other --seeds 2 --json /tmp/other.json

Roads the ``reference`` cannot drive are skipped (and counted).
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

from hybridtrack.roads.generate import check_drivable

CURVATURE_RATE = 18.0 * 12.0  # [m^2] metres of clothoid per 1/m of curvature change: 0 to R 18 m over 12 m


def _r(x: float) -> float:
    return round(float(x), 3)


def draw(seed: int) -> dict:
    rng = np.random.default_rng([seed, 7919])
    u = lambda lo, hi: float(rng.uniform(lo, hi))  # noqa: E731
    width = round(u(2.8, 3.9), 2)
    same = int(rng.choice([1, 2], p=[0.6, 0.4]))
    opposing = int(rng.choice([0, 1], p=[0.3, 0.7]))
    lanes = {"width": width, "same_direction": same, "opposing": opposing, "ego": int(rng.integers(1, same + 1))}
    a_lat, cap = u(1.6, 2.8), float(5 * int(rng.integers(6, 19)))  # cap 30-90 km/h

    # geometry: straight start, a random walk of curvature over clothoids, straight end
    segs = [{"type": "straight", "length": _r(u(40.0, 70.0))}]
    s, k, target = segs[0]["length"], 0.0, u(500.0, 1400.0)
    ks = [(0.0, 0.0), (s, 0.0)]  # (station, curvature) knots
    while s < target:
        length = u(10.0, 90.0)
        if rng.random() < 0.33:
            k1 = 0.0
        else:
            k1 = float(rng.choice([-1.0, 1.0])) / math.exp(u(math.log(18.0), math.log(600.0)))
        length = max(length, abs(k1 - k) * CURVATURE_RATE)  # a change of curvature a driver can follow
        segs.append({"type": "clothoid", "length": _r(length), "curvature_start": round(k, 6),
                     "curvature_end": round(k1, 6)})
        s += segs[-1]["length"]
        k = k1
        ks.append((s, k))
    if k != 0.0:
        length = max(20.0, abs(k) * CURVATURE_RATE)
        segs.append({"type": "clothoid", "length": _r(length), "curvature_start": round(k, 6), "curvature_end": 0.0})
        s += segs[-1]["length"]
        ks.append((s, 0.0))
    segs.append({"type": "straight", "length": 90.0})
    s += 90.0
    ks.append((s, 0.0))
    total = s

    grid = np.arange(0.0, total, 1.0)
    knot_s, knot_k = np.array(ks).T
    curvature = np.interp(grid, knot_s, knot_k)
    kk = np.abs(curvature)
    # speed: the lowest curve speed within braking distance ahead (1.5 m/s^2 from the cap), 5 km/h steps
    v_cap = cap / 3.6
    brake = int(v_cap ** 2 / (2 * 1.5)) + 10
    ahead = np.array([kk[i:i + brake].max() for i in range(len(grid))])
    v = np.minimum(v_cap, np.sqrt(a_lat / np.maximum(ahead, 1e-9))) * 3.6
    v = np.maximum(5.0 * np.floor(v / 5.0), 10.0)
    change = np.flatnonzero(np.diff(v)) + 1
    speed = [{"from": 0, "kmh": float(v[0])}] + [{"from": float(grid[i]), "kmh": float(v[i])} for i in change]

    def zone(lo: float, hi: float):
        zl = u(lo, hi)
        if total - 60.0 - zl <= 50.0:
            return None
        a = u(50.0, total - 60.0 - zl)
        return _r(a), _r(a + zl)

    def free(items, a, z):
        return all(z <= o["from"] or a >= o["to"] for o in items)

    gnss, tags, markings, bank = [], [], [], []
    for _ in range(int(rng.poisson(0.8 * total / 1000.0))):
        az = zone(40.0, 400.0)
        if az is None or not free(gnss, *az):
            continue
        quality = int(rng.choice([1, 2, 5], p=[0.5, 0.2, 0.3]))
        gnss.append({"from": az[0], "to": az[1], "quality": quality, "hdop": round(u(1.5, 7.0), 2),
                     "drift": round(u(0.05, 0.6), 2), "freeze": False})
        if rng.random() < 0.5:
            tags.append({"from": az[0], "to": az[1], "tag": "tunnel"})
    for _ in range(int(rng.poisson(2.0 * total / 1000.0))):
        az = zone(8.0, 40.0)
        if az is None or not free(tags, az[0] - 5, az[1] + 5):
            continue
        which = str(rng.choice(["curb_right", "center" if opposing else "curb_left", "left", "right"]))
        tags.append({"from": az[0], "to": az[1], "tag": "junction"})
        markings.append({"from": az[0], "to": az[1], "which": which, "type": "none"})
    for _ in range(int(rng.poisson(1.2 * total / 1000.0))):
        az = zone(30.0, 300.0)
        if az is None or not free(markings, *az):
            continue
        markings.append({"from": az[0], "to": az[1], "which": str(rng.choice(["all", "left", "right"])),
                         "type": "faint"})
    for _ in range(int(rng.poisson(0.3 * total / 1000.0))):
        az = zone(50.0, 250.0)
        if az is None or not free(bank, *az):
            continue
        i = int(np.clip((az[0] + az[1]) / 2, 0, len(grid) - 1))
        sign = np.sign(curvature[i]) or 1.0
        bank.append({"from": az[0], "to": az[1], "deg": round(float(sign) * u(1.0, 6.0), 2)})

    data = {
        "name": f"other-{seed:05d}",
        "description": f"tools/other_roads.py road seed {seed}: {total:.0f} m, cap {cap:.0f} km/h, "
                       f"lateral-acceleration budget {a_lat:.2f} m/s2, clothoid chain",
        "origin": {"lat": round(36.0 + u(-0.05, 0.05), 6), "lon": round(127.5 + u(-0.05, 0.05), 6),
                   "heading_deg": round(u(-180.0, 180.0), 3), "utm_zone": 52},
        "lanes": lanes,
        "road": segs,
    }
    for key, items in (("markings", markings), ("tags", tags), ("gnss", gnss), ("bank", bank)):
        if items:
            data[key] = sorted(items, key=lambda z: z["from"])
    data["speed"] = speed
    data["start"] = {"s": 0.0, "lateral": round(u(-0.2, 0.2), 3), "yaw_deg": round(u(-1.5, 1.5), 3)}
    return data


def _write_and_check(args: tuple[int, str]) -> tuple[int, str | None]:
    seed, folder = args
    path = Path(folder) / f"other-{seed:05d}.yaml"
    path.write_text(yaml.safe_dump(draw(seed), sort_keys=False, width=120, default_flow_style=None), encoding="utf-8")
    why = check_drivable(path)
    if why is not None:
        path.unlink()
    return seed, why


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    kept, skipped, seed = 0, [], a.seed
    with ProcessPoolExecutor(a.workers) as ex:
        while kept < a.n:
            batch = [(k, str(out)) for k in range(seed, seed + a.n - kept)]
            seed += len(batch)
            for k, why in ex.map(_write_and_check, batch):
                if why is None:
                    kept += 1
                else:
                    skipped.append((k, why))
    print(f"{kept} roads in {out}; {len(skipped)} skipped (the reference failed)")
    for k, why in skipped:
        print(f"  other-{k:05d}: {why}")


if __name__ == "__main__":
    main()

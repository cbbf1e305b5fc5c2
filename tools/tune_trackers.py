"""Repeatable tuning of the three trackers' defaults (SPEC section 6, issue 4).

Starts from the authors' values and searches a small grid in the simulator (seed 0, the
paper's seven scenes, and for ``pp-vision`` also the circuit: the high-speed scene, where the
hybrids drive on it at 80-100 km/h and a slow filter makes the car weave). A candidate is
admissible when it reproduces the paper's behaviour:

- the Success column of Tables 4 and 5 for that tracker (all normal scenes and the junctions
  succeed; pp-gps and stanley-gps hold the intersection; only stanley-gps holds the roundabout;
  only pp-vision passes the tunnel);
- Pure pursuit's steering settles near 0 on the straight within 4 s (|delta| < 0.2 deg after);
- ``pp-vision`` holds the circuit;
- Stanley keeps oscillating on the straight (paper Fig. 11: within +-10 deg of steering wheel),
  here a steering-wheel standard deviation between 2 and 10 deg after 4 s.

Among admissible candidates the one with the smallest mean RMSE(steer) against the reference
driver wins. Run: ``python tools/tune_trackers.py [--json out/tuning.json]`` (a few minutes on
two cores). The result is written down in docs/trackers.md; the defaults in
hybridtrack/trackers/pure_pursuit.py and stanley.py are its winners.
"""

from __future__ import annotations

import argparse
import json
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace

import numpy as np

from hybridtrack.maps.scenario import load_scenario
from hybridtrack.metrics import summarize
from hybridtrack.sim import simulate
from hybridtrack.trackers import PP_GPS, PP_VISION, STANLEY, make_tracker
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

SCENES = ("straight", "slight_curve", "steep_curve", "junctions", "roundabout", "intersection", "tunnel")
EXTRA_SCENES = {"pp-vision": ("circuit",)}
PAPER_SUCCESS = {  # paper Tables 4 and 5
    "pp-vision": {"roundabout": False, "intersection": False, "tunnel": True},
    "pp-gps": {"roundabout": False, "intersection": True, "tunnel": False},
    "stanley-gps": {"roundabout": True, "intersection": True, "tunnel": False},
}
AUTHORS = {
    "pp-vision": {"kp": 0.95, "ki": 0.01, "kd": 0.03},
    "pp-gps": {"kp": 2.7, "ki": 0.13, "kd": 0.03},
    "stanley-gps": {"k": 0.4, "ks": 0.03, "k1": 0.35, "k2": 0.35},
}
GRID = {
    "pp-vision": [{"kp": kp} for kp in (0.95, 2.0, 3.0, 5.0, 8.0)],
    "pp-gps": [{"kp": kp} for kp in (1.5, 2.7, 5.0)],
    "stanley-gps": [{"k1": k1, "k2": k2, "k": k} for k1 in (0.35, 1.0) for k2 in (0.35, 1.0) for k in (0.4, 1.5)],
}


DEFAULTS = {"pp-vision": PP_VISION, "pp-gps": PP_GPS, "stanley-gps": STANLEY}


def make(name: str, change: dict, scenario):
    """The tracker by its registered name, with the authors' values and ``change`` on its parameters."""
    return make_tracker(name, CAR, scenario.hdmap, params=replace(DEFAULTS[name], **{**AUTHORS[name], **change}))


_REFERENCE: dict = {}


def _reference(scene: str, sc):
    if scene not in _REFERENCE:
        _REFERENCE[scene] = simulate(sc, "reference", 0)
    return _REFERENCE[scene]


def evaluate(args) -> dict:
    name, change = args
    out = {"tracker": name, "params": change, "scenes": {}}
    steer_rmse = []
    admissible = True
    for scene in SCENES + EXTRA_SCENES.get(name, ()):
        sc = load_scenario(scene)
        ref = _reference(scene, sc)
        run = simulate(sc, make(name, change, sc), 0)
        rec = summarize(run, ref)
        expected = PAPER_SUCCESS[name].get(scene, True)
        out["scenes"][scene] = {"success": rec["success"], "expected": expected,
                                "rmse_steer_deg": rec["rmse_steer_deg"]}
        admissible &= rec["success"] == expected
        if rec["rmse_steer_deg"] is not None:
            steer_rmse.append(rec["rmse_steer_deg"])
        if scene == "straight":
            late = run.t > 4.0
            wheel = np.degrees(run.steer_cmd[late]) * CAR.steering_ratio
            out["straight_wheel_std_deg"] = float(np.std(wheel))
            out["straight_max_road_deg_after_4s"] = float(np.max(np.abs(np.degrees(run.steer_cmd[late]))))
            if name.startswith("pp-"):
                admissible &= out["straight_max_road_deg_after_4s"] < 0.2
            else:
                admissible &= 2.0 <= out["straight_wheel_std_deg"] <= 10.0
    out["admissible"] = bool(admissible)
    out["mean_rmse_steer_deg"] = float(np.mean(steer_rmse)) if steer_rmse else math.inf
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write every candidate's results here")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    tasks = [(name, change) for name, grid in GRID.items() for change in grid]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(evaluate, tasks))
    print(f"{'tracker':12s} {'params':34s} admissible  mean RMSE(steer)  wheel std  failures")
    best = {}
    for r in results:
        fails = [s for s, v in r["scenes"].items() if v["success"] != v["expected"]]
        print(f"{r['tracker']:12s} {json.dumps(r['params']):34s} {str(r['admissible']):10s} "
              f"{r['mean_rmse_steer_deg']:9.3f} deg   {r['straight_wheel_std_deg']:6.2f}    {','.join(fails) or '-'}")
        incumbent = best.get(r["tracker"], {}).get("mean_rmse_steer_deg", math.inf)
        if r["admissible"] and r["mean_rmse_steer_deg"] < incumbent:
            best[r["tracker"]] = r
    print("\nchosen (smallest mean RMSE(steer) among admissible):")
    defaults = {name: asdict(p) for name, p in DEFAULTS.items()}
    for name in GRID:
        chosen = best.get(name)
        if chosen is None:
            print(f"  {name}: no admissible candidate")
            continue
        params = {**AUTHORS[name], **chosen["params"]}
        same = all(math.isclose(defaults[name][k], v) for k, v in params.items())
        print(f"  {name}: {params}  ({'= the shipped defaults' if same else 'differs from the shipped defaults'})")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"results": results, "chosen": {k: v["params"] for k, v in best.items()}}, f, indent=2)


if __name__ == "__main__":
    main()

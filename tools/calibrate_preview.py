"""Calibrate the observer's forecast (hybridtrack/observer/preview.py) against real runs.

Runs the single trackers and stanley-plus on tuning roads (or reads a campaign JSON that has
them), builds the Preview of every road, and counts, per tracker and oscillation factor, how
often the forecast first falls below zero at or before the real failure (TP), after it or never
(FN), on a road the tracker drove through (FP), or nowhere on such a road (TN). Only failures with reliable inputs
count (GPS reliable over the last 2 s for the GPS trackers, at least half the frames passing
equation 7 for pp-vision): the forecast is about geometry and dynamics, not sensor outages.

    python tools/calibrate_preview.py --generate 60 --seed 0 --profile mixed   # tuning roads only
    python tools/calibrate_preview.py --campaign out/tune.json                 # runs already made

The defaults of PreviewParams came from this on the tuning roads (road seeds 0-59 mixed, 0-29
urban and rural; docs/observer.md).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from dataclasses import replace

import numpy as np

from hybridtrack.campaign import run_campaign
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.observer.preview import Preview, PreviewParams
from hybridtrack.roads import generate_roads
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

# each tracker calibrated and its role in the forecast (stanley-plus fills Stanley's row in ``hybrid``)
ROLES = {"pp-vision": "pp-vision", "pp-gps": "pp-gps", "stanley-gps": "stanley-gps", "stanley-plus": "stanley-gps"}


def inputs_reliable(rec: dict) -> bool:
    if rec["success"]:
        return True
    sig = rec["failure"]["signals_2s"]
    if rec["tracker"] == "pp-vision":
        return (sig["lane_reliable"] or 0.0) > 0.5
    return sig["gps_reliable"] == 1.0


def confusion(runs: list[dict], tracker: str, params: PreviewParams, threshold: float = 0.0) -> dict:
    out = dict.fromkeys(("TP", "FN", "FP", "TN"), 0)
    for rec in runs:
        if rec["tracker"] != tracker or rec.get("error") or not inputs_reliable(rec):
            continue
        sc = load_scenario(rec["file"])
        role = ROLES[tracker]
        room = Preview(sc.hdmap, IONIQ_ELECTRIC_2020, params, trackers=(role,)).room[role]
        bad = np.flatnonzero(np.isfinite(room) & (room < threshold))  # -inf: no vision path, not geometry
        first = float(bad[0]) * params.grid if len(bad) else None
        if not rec["success"]:
            out["TP" if first is not None and first <= rec["failed_at_m"] + 10.0 else "FN"] += 1
        else:
            out["FP" if first is not None and first < sc.hdmap.length - 30.0 else "TN"] += 1
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--campaign", help="a campaign JSON with the single trackers' runs")
    ap.add_argument("--generate", type=int, default=30, help="else: generate this many tuning roads")
    ap.add_argument("--seed", type=int, default=0, help="road seed (below 1000: tuning roads)")
    ap.add_argument("--profile", default="mixed")
    ap.add_argument("--factors", type=float, nargs="+", default=[1.0, 1.5, 2.0, 3.0])
    args = ap.parse_args()
    if args.campaign:
        with open(args.campaign) as f:
            runs = json.load(f)["runs"]
    else:
        if args.seed + args.generate > 1000:
            raise SystemExit("tune on road seeds below 1000 only (SPEC section 12)")
        tmp = tempfile.mkdtemp(prefix="calibrate-")
        files = generate_roads(args.generate, args.seed, tmp, args.profile).written
        runs = run_campaign(files, ["reference", *ROLES])["runs"]
    print("| tracker | factor | TP | FN | FP | TN |\n|---|---|---|---|---|---|")
    for tracker in ROLES:
        base = PreviewParams(stanley=tracker) if tracker == "stanley-plus" else PreviewParams()
        for f in args.factors if tracker != "pp-vision" else [None]:
            params = base if f is None else replace(base, oscillation_pp_gps=f, oscillation_stanley=f,
                                                    oscillation_stanley_plus=f)
            c = confusion(runs, tracker, params)
            print(f"| {tracker} | {'-' if f is None else f} | {c['TP']} | {c['FN']} | {c['FP']} | {c['TN']} |")


if __name__ == "__main__":
    main()

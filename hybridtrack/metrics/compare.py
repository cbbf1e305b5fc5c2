"""A tracker against a baseline over the same scenes and seeds, run by run (paired).

The question of the hybrid observer: does ``hybrid`` switch more smoothly than ``hybrid-paper``
(a smaller largest steering jump at a switch) without steering worse (RMSE(steer) no worse)?
With one seed a difference is one sample; over seeds the paired difference of RMSE(steer) has
a mean and a standard error, and the count of runs where the tracker is no worse says how
often it holds.
"""

from __future__ import annotations

import math

import numpy as np


def _largest_jump(runs: list[dict]) -> float | None:
    """The largest jump at a switch over the runs [deg]; None when none of them switched."""
    jumps = [r["max_switch_jump_deg"] for r in runs if r.get("max_switch_jump_deg") is not None]
    return max(jumps) if jumps else None


def compare(records: list[dict], tracker: str = "hybrid", baseline: str = "hybrid-paper") -> list[dict]:
    """One record per scene where both ran with the same seeds (bench records, SPEC section 10)."""
    runs = {(r["scenario"], r["tracker"], r["seed"]): r for r in records}
    out = []
    for scene in dict.fromkeys(r["scenario"] for r in records):
        seeds = sorted(k for (s, t, k) in runs if s == scene and t == tracker and (s, baseline, k) in runs)
        if not seeds:
            continue
        ours = [runs[(scene, tracker, k)] for k in seeds]
        theirs = [runs[(scene, baseline, k)] for k in seeds]
        steer = np.array([(a["rmse_steer_deg"], b["rmse_steer_deg"]) for a, b in zip(ours, theirs, strict=True)
                          if a["success"] and b["success"]], dtype=float).reshape(-1, 2)
        diff = steer[:, 0] - steer[:, 1]
        n = len(diff)
        jump, base_jump = _largest_jump(ours), _largest_jump(theirs)
        out.append({
            "scenario": scene, "tracker": tracker, "baseline": baseline, "seeds": seeds,
            "success": sum(bool(r["success"]) for r in ours),
            "baseline_success": sum(bool(r["success"]) for r in theirs),
            # RMSE(steer) over the seeds where both succeeded
            "rmse_steer_deg": float(steer[:, 0].mean()) if n else None,
            "baseline_rmse_steer_deg": float(steer[:, 1].mean()) if n else None,
            "rmse_steer_diff_deg": float(diff.mean()) if n else None,
            "rmse_steer_diff_se_deg": float(diff.std(ddof=1) / math.sqrt(n)) if n > 1 else None,
            "steer_no_worse_runs": int(np.count_nonzero(diff <= 0.0)),
            "paired_runs": n,
            "switches": max(r["switches"] for r in ours),
            "baseline_switches": max(r["switches"] for r in theirs),
            "max_switch_jump_deg": jump,
            "baseline_max_switch_jump_deg": base_jump,
            # a run without a switch has no jump; None where neither switched
            "jump_smaller": None if jump is None and base_jump is None else (jump or 0.0) < (base_jump or 0.0),
        })
    return out

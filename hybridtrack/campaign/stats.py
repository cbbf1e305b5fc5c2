"""Campaign statistics: success rates with Wilson intervals, the best-single-tracker bound, causes.

A campaign's unit is a drive: one road with one noise seed. Every tracker drives it once.
"""

from __future__ import annotations

import math
from collections import Counter

SINGLE_TRACKERS = ("pp-vision", "pp-gps", "stanley-gps")
REFERENCE = "reference"


def wilson(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % for the default z); (0, 1) for n = 0.

    Unlike the normal approximation it stays inside [0, 1] and is honest at 0 or n successes.
    """
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got {successes} of {n}")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom
    lo, hi = centre - half, centre + half
    return (0.0 if successes == 0 else max(0.0, lo)), (1.0 if successes == n else min(1.0, hi))


def drive_key(rec: dict) -> tuple[str, int]:
    """A drive: the road (its file, or its name for a built-in) and the noise seed."""
    return rec.get("file") or rec["scenario"], rec["seed"]


def _rate(successes: int, n: int) -> dict:
    lo, hi = wilson(successes, n)
    return {"runs": n, "successes": successes, "success_rate": successes / n if n else None, "wilson95": [lo, hi]}


def summarize_campaign(records: list[dict], trackers: list[str]) -> dict:
    """The campaign's ``summary`` (SPEC section 10): per tracker ``runs``, ``successes``,
    ``success_rate``, ``wilson95``; ``best_single`` (drives where at least one of the single trackers
    that ran succeeds) with, per hybrid, ``missed``; the same on the drives the reference completes;
    and the failure causes per tracker."""
    by_drive: dict[tuple[str, int], dict[str, dict]] = {}
    for rec in records:
        by_drive.setdefault(drive_key(rec), {})[rec["tracker"]] = rec
    summary: dict = {}
    for t in trackers:
        recs = [r for r in records if r["tracker"] == t]
        summary[t] = {**_rate(sum(bool(r["success"]) for r in recs), len(recs)),
                      "errors": sum(1 for r in recs if r.get("error"))}

    ref_ok = [k for k, d in by_drive.items() if REFERENCE in d and d[REFERENCE]["success"]]
    singles = [t for t in SINGLE_TRACKERS if t in trackers]
    bound = [k for k, d in by_drive.items() if any(t in d and d[t]["success"] for t in singles)]
    hybrids = [t for t in trackers if t.startswith("hybrid")]

    def on(drives: list[tuple[str, int]]) -> dict:
        out = {"drives": len(drives)}
        for t in trackers:
            ok = sum(1 for k in drives if t in by_drive[k] and by_drive[k][t]["success"])
            out[t] = _rate(ok, sum(1 for k in drives if t in by_drive[k]))
        return out

    summary["drives"] = len(by_drive)
    summary["roads"] = len({k[0] for k in by_drive})
    summary["seeds"] = sorted({k[1] for k in by_drive})
    summary["reference_ok"] = on(ref_ok) if REFERENCE in trackers else None
    best = {"singles": singles, "drives": len(bound)}
    for h in hybrids:
        missed = [k for k in bound if h in by_drive[k] and not by_drive[k][h]["success"]]
        best[h] = {"missed": [{"road": k[0], "scenario": by_drive[k][h]["scenario"], "seed": k[1]} for k in missed],
                   **_rate(len(bound) - len(missed), len(bound))}
    summary["best_single"] = best
    summary["not_drivable"] = sorted({by_drive[k][REFERENCE]["scenario"] for k, d in by_drive.items()
                                      if REFERENCE in d and not d[REFERENCE]["success"]
                                      and not d[REFERENCE].get("error")})  # a crash is an error, not the road
    summary["causes"] = {t: dict(Counter(r["cause"] for r in records if r["tracker"] == t and not r["success"]))
                         for t in trackers}
    return summary


__all__ = ["SINGLE_TRACKERS", "drive_key", "summarize_campaign", "wilson"]

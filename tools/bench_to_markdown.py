"""Turn ``hybridtrack bench --json`` output into the README's Markdown table.

    python tools/bench_to_markdown.py out/bench.json > out/bench.md

Each cell: success (O / X), then RMSE(steer) in degrees of road-wheel angle; for a failed run,
its shadow-mode RMSE(steer) in parentheses (as the paper reports the failed trackers).
"""

from __future__ import annotations

import json
import sys


def cell(rec: dict) -> str:
    if rec["success"]:
        return f"O {rec['rmse_steer_deg']:.3f}"
    shadow = rec.get("rmse_steer_shadow_deg")
    return "X" + (f" ({shadow:.3f})" if shadow is not None else "")


def main(path: str) -> None:
    with open(path, encoding="utf-8") as f:
        runs = json.load(f)["runs"]
    trackers = list(dict.fromkeys(r["tracker"] for r in runs))
    scenes = list(dict.fromkeys(r["scenario"] for r in runs))
    by = {(r["scenario"], r["tracker"]): r for r in runs}
    print("| scene | " + " | ".join(trackers) + " |")
    print("|---|" + "---|" * len(trackers))
    for s in scenes:
        print(f"| {s} | " + " | ".join(cell(by[(s, t)]) if (s, t) in by else "" for t in trackers) + " |")


if __name__ == "__main__":
    main(sys.argv[1])

"""Turn ``hybridtrack campaign --json`` outputs into the README's Markdown tables.

    python tools/campaign_to_markdown.py out/campaign.json [out/campaign-urban.json ...]

One row per profile of generated roads (or per file of other roads), split by noise seed:
successes / drives (Wilson 95 %) over the drives the reference completes, the size of the
best-single-tracker bound and how many of its drives each hybrid misses; then the ones
``hybrid`` misses.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from hybridtrack.campaign.stats import summarize_campaign
from hybridtrack.roads import PROFILES


def pct(rate: dict) -> str:
    lo, hi = rate["wilson95"]
    return f"{rate['successes']}/{rate['runs']} ({100 * lo:.0f}-{100 * hi:.0f} %)"


def main(paths: list[str]) -> None:
    rows, misses = [], []
    for path in paths:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
        trackers = data["summary"]["trackers"]
        groups: dict[str, list[dict]] = {}  # generated roads by profile (the name's prefix), else the file
        for r in data["runs"]:
            prefix = r["scenario"].rsplit("-", 1)[0]
            groups.setdefault(prefix if prefix in PROFILES else Path(path).stem, []).append(r)
        for label, group in groups.items():
            for seed in [*data["summary"]["seeds"], None]:
                runs = [r for r in group if seed is None or r["seed"] == seed]
                s = summarize_campaign(runs, trackers)
                name = f"{label}, seed {seed}" if seed is not None else f"{label}, all"
                ok = s["reference_ok"]
                rows.append(f"| {name} | {s['drives']} | "
                            + " | ".join(pct(ok[t]) for t in trackers if t != "reference")
                            + f" | {s['best_single']['drives']} | "
                            + " | ".join(str(len(s["best_single"][h]["missed"])) for h in ("hybrid-paper", "hybrid")
                                         if h in s["best_single"]) + " |")
                if seed is None and "hybrid" in s["best_single"]:
                    misses += [f"{m['scenario']}/{m['seed']}" for m in s["best_single"]["hybrid"]["missed"]]
    head = [t for t in trackers if t != "reference"]
    print("| roads | drives the reference completes | " + " | ".join(head)
          + " | best-single bound | missed by hybrid-paper | missed by hybrid |")
    print("|---|---|" + "---|" * len(head) + "---|---|---|")
    print("\n".join(rows))
    print(f"\nhybrid's misses on the bound: {', '.join(misses) or 'none'}")


if __name__ == "__main__":
    main(sys.argv[1:])

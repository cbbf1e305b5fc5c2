"""Pictures of a campaign (matplotlib; written by ``hybridtrack campaign --report DIR``).

- ``success_rates.png``: success per tracker with its Wilson 95 % interval, on every drive and on
  the drives the reference completes.
- ``curvature_speed.png``: success against curvature x speed squared: every curve each tracker
  drove through (grey) and where it failed (red), over the lines of constant lateral
  acceleration v^2 kappa; below, the share of curves passed per band of v^2 kappa.
- ``worst_K_ROAD_seedS.png``: the worst drives (a hybrid failing first, then the most trackers
  failing), run again and drawn like the bench's scene plots.

A fault campaign's (``hybridtrack faults --report DIR``):

- ``fault_outcomes.png``: the share of runs that stayed in lane, stopped safely or left the lane,
  per tracker and intensity, with Wilson 95 % intervals on leaving the lane;
- ``fault_kinds.png``: the share that stayed in lane and completed, per fault kind (rows) and
  tracker x intensity (columns), over the runs whose schedule has that kind.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hybridtrack.campaign.stats import REFERENCE, drive_key  # noqa: E402
from hybridtrack.sim.plots import COLORS, plot_scenario_comparison  # noqa: E402
from hybridtrack.units import KMH_PER_MPS  # noqa: E402

DEMAND_BANDS = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0)  # [m/s^2]


def plot_success_rates(summary: dict, trackers: list[str], path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4.5))
    x = np.arange(len(trackers))
    groups = [("every drive", {t: summary[t] for t in trackers})]
    if summary.get("reference_ok"):
        groups.append((f"drives the reference completes ({summary['reference_ok']['drives']})",
                       {t: summary["reference_ok"][t] for t in trackers}))
    width = 0.38
    for k, (label, rates) in enumerate(groups):
        rate = np.array([rates[t]["success_rate"] or 0.0 for t in trackers])
        lo = np.array([rates[t]["wilson95"][0] for t in trackers])
        hi = np.array([rates[t]["wilson95"][1] for t in trackers])
        ax.bar(x + (k - 0.5) * width, rate, width, yerr=[rate - lo, hi - rate], capsize=3, label=label,
               color=[COLORS.get(t, "tab:gray") for t in trackers], alpha=1.0 if k else 0.55, edgecolor="black")
    ax.set_xticks(x, trackers)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (Wilson 95 %)")
    ax.set_title(f"{summary['drives']} drives: {summary['roads']} roads x seeds {summary['seeds']}")
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _curve_points(runs: list[dict], roads: dict[str, dict], tracker: str):
    """(kappa, v^2, failed here) for every curve the tracker met; a failure is placed at its own point."""
    passed, failed = [], []
    for rec in runs:
        if rec["tracker"] != tracker or rec.get("error"):
            continue
        road = roads.get(rec.get("file") or rec["scenario"])
        if road is None:
            continue
        end = rec["failed_at_m"] if not rec["success"] and rec["failed_at_m"] is not None else np.inf
        passed += [(k, v * v) for s, k, v in road["curves"] if s < end - 20.0]
        if not rec["success"] and rec.get("failure"):
            f = rec["failure"]
            r = f["road"].get("min_radius_m")
            failed.append((1.0 / r if r else 1e-4, (f["speed_kmh"] / KMH_PER_MPS) ** 2))
    return np.array(passed).reshape(-1, 2), np.array(failed).reshape(-1, 2)


def plot_curvature_speed(runs: list[dict], roads: list[dict], trackers: list[str], path: Path) -> Path:
    trackers = [t for t in trackers if t != REFERENCE] or trackers
    by_file = {r["file"]: r for r in roads}
    fig, axes = plt.subplots(2, len(trackers), figsize=(3.6 * len(trackers), 7), squeeze=False,
                             gridspec_kw={"height_ratios": [2, 1]})
    kk = np.geomspace(1e-3, 0.1, 50)
    for j, t in enumerate(trackers):
        ax, bx = axes[0, j], axes[1, j]
        passed, failed = _curve_points(runs, by_file, t)
        for a in (1.0, 2.0, 3.0):
            ax.plot(kk, a / kk, color="0.8", lw=0.8)
            ax.text(kk[-1], a / kk[-1], f"{a:g} m/s2", fontsize=6, color="0.5", ha="right")
        if len(passed):
            ax.scatter(passed[:, 0], passed[:, 1], s=6, color="0.6", alpha=0.5, label="curve passed")
        if len(failed):
            ax.scatter(failed[:, 0], failed[:, 1], s=30, color="red", marker="x", label="failed here")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(1e-3, 0.1)
        ax.set_ylim(5.0, 1200.0)
        ax.set_title(t, color=COLORS.get(t, "black"))
        ax.set_xlabel("curvature [1/m]")
        if j == 0:
            ax.set_ylabel("speed squared [m2/s2]")
        if len(passed) or len(failed):
            ax.legend(fontsize=7, loc="lower left")
        # share of curves passed per band of v^2 kappa
        demand_p = passed[:, 0] * passed[:, 1] if len(passed) else np.zeros(0)
        demand_f = failed[:, 0] * failed[:, 1] if len(failed) else np.zeros(0)
        bands = np.array(DEMAND_BANDS)
        n_p = np.histogram(demand_p, bands)[0]
        n_f = np.histogram(demand_f, bands)[0]
        n = n_p + n_f
        share = np.where(n > 0, n_p / np.maximum(n, 1), np.nan)
        bx.bar(0.5 * (bands[1:] + bands[:-1]), share, np.diff(bands) * 0.9, color=COLORS.get(t, "tab:gray"))
        bx.set_ylim(0, 1.05)
        bx.set_xlabel("v^2 kappa [m/s2]")
        if j == 0:
            bx.set_ylabel("curves passed")
    fig.suptitle("success against curvature x speed squared")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def worst_drives(runs: list[dict], n: int) -> list[tuple[str, int]]:
    """Drives ordered by badness: a hybrid failed, then how many trackers failed; only those the
    reference completes and some tracker failed."""
    by_drive: dict[tuple[str, int], list[dict]] = {}
    for rec in runs:
        by_drive.setdefault(drive_key(rec), []).append(rec)
    scored = []
    for key, recs in by_drive.items():
        ref = next((r for r in recs if r["tracker"] == REFERENCE), None)
        failed = [r for r in recs if not r["success"]]
        if ref is None or not ref["success"] or not failed:
            continue
        hybrid_failed = sum(r["tracker"].startswith("hybrid") for r in failed)
        scored.append((-hybrid_failed, -len(failed), key))
    return [k for *_, k in sorted(scored)[:n]]


def write_report(result: dict, out: str | Path, trackers: list[str], worst: int = 3,
                 perception: str = "oracle", vehicle=None) -> list[Path]:
    """The campaign's plots; the worst drives are driven again (with ``vehicle``, a VehicleParams;
    None: the Ioniq) to draw them."""
    from hybridtrack.campaign.runner import run_drive
    from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [plot_success_rates(result["summary"], trackers, out / "success_rates.png"),
             plot_curvature_speed(result["runs"], result["roads"], trackers, out / "curvature_speed.png")]
    for k, (file, seed) in enumerate(worst_drives(result["runs"], worst), start=1):
        drive = run_drive(file, trackers, seed, perception, keep=True, vehicle=vehicle or IONIQ_ELECTRIC_2020)
        res = drive["results"]
        runs = [res[t] for t in trackers if t in res]
        name = f"worst_{k}_{Path(file).stem}_seed{seed}.png"
        paths.append(plot_scenario_comparison(runs, res[REFERENCE], out / name))
    return paths


OUTCOME_COLORS = {"in_lane": "#4c9a2a", "safe_stop": "#e0a100", "left_lane": "#c0392b"}


def plot_fault_outcomes(summary: dict, path: Path) -> Path:
    trackers, intensities = summary["trackers"], summary["intensities"]
    cols = [(t, i) for t in trackers for i in intensities]
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(cols) + 2.0), 4.5))
    x = np.arange(len(cols))
    bottom = np.zeros(len(cols))
    for o, color in OUTCOME_COLORS.items():
        share = np.array([summary[t]["by_intensity"][i][o]["rate"] or 0.0 for t, i in cols])
        ax.bar(x, 100 * share, bottom=100 * bottom, color=color, label=o.replace("_", " "), width=0.7)
        bottom += share
    lo = np.array([summary[t]["by_intensity"][i]["left_lane"]["wilson95"][0] for t, i in cols])
    hi = np.array([summary[t]["by_intensity"][i]["left_lane"]["wilson95"][1] for t, i in cols])
    mid = np.array([summary[t]["by_intensity"][i]["left_lane"]["rate"] or 0.0 for t, i in cols])
    ax.errorbar(x, 100 * (1.0 - mid), yerr=[100 * (hi - mid), 100 * (mid - lo)], fmt="none", ecolor="k", capsize=3,
                lw=1)
    ax.set_xticks(x, [f"{t}\n{i}" for t, i in cols], fontsize=8)
    ax.set_ylabel("runs [%]")
    ax.set_ylim(0, 100)
    ax.set_title("Fault runs: outcome per tracker and intensity\n(bars: left the lane, Wilson 95 %)", fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_fault_kinds(summary: dict, runs: list[dict], path: Path) -> Path:
    trackers, intensities = summary["trackers"], summary["intensities"]
    cols = [(t, i) for t in trackers for i in intensities]
    kinds = [k for k in dict.fromkeys(k for r in runs for k in sorted(r["kinds"]))]
    grid = np.full((len(kinds), len(cols)), np.nan)
    for c, (t, i) in enumerate(cols):
        for k_, k in enumerate(kinds):
            mine = [r for r in runs if r["tracker"] == t and r["intensity"] == i and k in r["kinds"]]
            if mine:
                grid[k_, c] = 100.0 * sum(r["outcome"] == "in_lane" for r in mine) / len(mine)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.0 * len(cols) + 3.0), 0.32 * len(kinds) + 2.0))
    im = ax.imshow(grid, cmap="RdYlGn", vmin=0, vmax=100, aspect="auto")
    for (k_, c), v in np.ndenumerate(grid):
        if np.isfinite(v):
            ax.text(c, k_, f"{v:.0f}", ha="center", va="center", fontsize=7)
    ax.set_xticks(np.arange(len(cols)), [f"{t}\n{i}" for t, i in cols], fontsize=8)
    ax.set_yticks(np.arange(len(kinds)), kinds, fontsize=8)
    ax.set_title("In lane and completed [%], runs whose schedule has the fault kind")
    fig.colorbar(im, ax=ax, fraction=0.03)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_fault_report(result: dict, out: str | Path) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return [plot_fault_outcomes(result["summary"], out / "fault_outcomes.png"),
            plot_fault_kinds(result["summary"], result["runs"], out / "fault_kinds.png")]


__all__ = ["plot_curvature_speed", "plot_fault_kinds", "plot_fault_outcomes", "plot_success_rates", "worst_drives",
           "write_fault_report", "write_report"]

"""Pictures of runs (matplotlib; the algorithms never import this module).

- ``plot_run``: trajectory against the ideal path with the lane corridor and the painted lines,
  steering against the reference, cross-track error along the route.
- ``plot_scenario_comparison``: every tracker's trajectory and steering on one scenario.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hybridtrack.sim.result import SimResult  # noqa: E402
from hybridtrack.units import deg  # noqa: E402

COLORS = {"reference": "black", "pp-vision": "tab:green", "pp-gps": "tab:blue", "stanley-gps": "tab:orange",
          "hybrid-paper": "tab:purple", "hybrid": "tab:red"}


def _draw_map(ax, r: SimResult, x0: float, y0: float) -> None:
    hd = r.scenario.hdmap
    left, right = hd.corridor_lines()
    ax.fill(np.concatenate([left[:, 0], right[::-1, 0]]) - x0, np.concatenate([left[:, 1], right[::-1, 1]]) - y0,
            color="0.92", zorder=0, label="lane corridor")
    for b in hd.boundaries:
        paint = b.painted()
        pts = np.where(paint[:, None], b.points, np.nan)
        color = "gold" if b.kind == "center" else "0.55"
        ax.plot(pts[:, 0] - x0, pts[:, 1] - y0, color=color, lw=1.0, zorder=1)
    ax.plot(hd.route.x - x0, hd.route.y - y0, "k--", lw=0.8, label="ideal path", zorder=2)


def plot_run(r: SimResult, reference: SimResult | None, path: str | Path) -> Path:
    """Three panels: trajectory, steering vs the reference, cross-track error; saved as PNG."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    x0, y0 = float(r.scenario.hdmap.route.x[0]), float(r.scenario.hdmap.route.y[0])
    fig, axes = plt.subplots(1, 3, figsize=(16, 5), gridspec_kw={"width_ratios": [1.2, 1, 1]})
    ax = axes[0]
    _draw_map(ax, r, x0, y0)
    ax.plot(r.x - x0, r.y - y0, color=COLORS.get(r.tracker, "tab:red"), lw=1.5, label=r.tracker, zorder=3)
    if not r.success:
        ax.plot(r.x[-1] - x0, r.y[-1] - y0, "rx", ms=12, mew=3, label="success lost", zorder=4)
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_title(f"{r.scenario.name}: {r.tracker} ({'success' if r.success else 'failed'})")
    ax.legend(loc="best", fontsize=8)

    ax = axes[1]
    if reference is not None:
        ax.plot(reference.s, deg(reference.steer_cmd), color="black", lw=1.0, label="reference")
    ax.plot(r.s, deg(r.steer_cmd), color=COLORS.get(r.tracker, "tab:red"), lw=1.0, label=f"{r.tracker} command")
    ax.set_xlabel("station [m]")
    ax.set_ylabel("road-wheel angle [deg]")
    ax.set_title("steering")
    ax.legend(fontsize=8)

    ax = axes[2]
    hd = r.scenario.hdmap
    ax.fill_between(hd.route.s, -hd.corridor_right, hd.corridor_left, color="0.92", label="corridor (rear axle)")
    ax.plot(r.s, r.lateral, color=COLORS.get(r.tracker, "tab:red"), lw=1.0, label="cross-track error")
    ax.set_xlim(r.s[0], max(r.s[-1], r.s[0] + 1))
    ax.set_ylim(-max(2.0, float(np.max(np.abs(r.lateral))) * 1.2), max(2.0, float(np.max(np.abs(r.lateral))) * 1.2))
    ax.set_xlabel("station [m]")
    ax.set_ylabel("lateral offset [m] (+ left)")
    ax.set_title("cross-track error")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def gps_reliability(r: SimResult) -> np.ndarray:
    """Per tick: the received fix is RTK fixed with HDOP < 3 (paper Table 2)."""
    return (r.gnss_quality == 4) & (r.gnss_hdop < 3.0)


def _shade_gps(ax, r: SimResult) -> None:
    """Cyan where GPS is reliable, magenta where it is not (paper Fig. 12), along the station."""
    ok = gps_reliability(r)
    edges = np.flatnonzero(np.diff(ok.astype(int))) + 1
    for a, b in zip(np.concatenate([[0], edges]), np.concatenate([edges, [len(ok)]]), strict=True):
        if b > a:
            ax.axvspan(r.s[a], r.s[b - 1], color="cyan" if ok[a] else "magenta", alpha=0.12, lw=0)


def plot_timeline(r: SimResult, path: str | Path) -> Path:
    """Which tracker held control, with the three reliability signals, along the route."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(4, 1, figsize=(12, 6.5), sharex=True, gridspec_kw={"height_ratios": [2, 1, 1, 1]})
    names = r.active_names
    active = np.where(r.active >= 0, r.active, np.nan)
    axes[0].plot(r.s, active, drawstyle="steps-post", color="black")
    axes[0].set_yticks(range(len(names)), names)
    axes[0].set_ylabel("in control")
    axes[0].set_title(f"{r.scenario.name}: {r.tracker}, {np.count_nonzero(np.diff(r.active[r.active >= 0]))} switches")
    axes[1].fill_between(r.s, gps_reliability(r), step="post", color="tab:cyan")
    axes[1].set_ylabel("GPS")
    if r.lanes is not None and len(r.lanes.t):
        s_lane = np.interp(r.lanes.t, r.t, r.s)
        axes[2].fill_between(s_lane, r.lanes.reliability, step="post", color="tab:green")
    axes[2].set_ylabel("lanes")
    hd = r.scenario.hdmap
    axes[3].fill_between(r.s, [hd.is_complex(s) for s in r.s], step="post", color="tab:orange")
    axes[3].set_ylabel("map: complex")
    axes[3].set_xlabel("station [m]")
    for ax in axes[1:]:
        ax.set_ylim(-0.1, 1.1)
        ax.set_yticks([0, 1])
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_scenario_comparison(runs: list[SimResult], reference, path: str | Path) -> Path:
    """All trackers on one scenario: trajectories over the map, and steering against the reference,
    on a background that shows where GPS was reliable (cyan) or not (magenta)."""
    path = Path(path)
    r0 = runs[0]
    x0, y0 = float(r0.scenario.hdmap.route.x[0]), float(r0.scenario.hdmap.route.y[0])
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(15, 6))
    _draw_map(ax, r0, x0, y0)
    _shade_gps(ax2, r0)
    for r in runs:
        c = COLORS.get(r.tracker)
        ax.plot(r.x - x0, r.y - y0, color=c, lw=1.3, label=f"{r.tracker}{'' if r.success else ' (failed)'}")
        if not r.success:
            ax.plot(r.x[-1] - x0, r.y[-1] - y0, "x", color=c, ms=10, mew=2)
        ax2.plot(r.s, deg(r.steer_cmd), color=c, lw=1.0, label=r.tracker)
    if all(r.tracker != "reference" for r in runs):
        ax2.plot(reference.s, deg(reference.steer_cmd), color="black", lw=1.6, ls=":", label="reference")
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_title(r0.scenario.name)
    ax.legend(fontsize=8)
    ax2.set_xlabel("station [m]")
    ax2.set_ylabel("road-wheel angle command [deg]")
    ax2.set_title("steering")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

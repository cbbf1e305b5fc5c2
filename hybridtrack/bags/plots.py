"""The replay's picture: each tracker's steering against the driven steering."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_replay(result, path: str | Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 4), constrained_layout=True)
    t_d, s_d = result.driven
    if len(t_d):
        ax.step(t_d, np.degrees(s_d), where="post", color="k", lw=1.5, label="driven")
    for name, tr in result.traces.items():
        ax.plot(tr.t, np.degrees(np.asarray(tr.steer, dtype=float)), lw=0.9, label=name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("steering [deg]")
    ax.set_title(f"replay of {Path(result.bag).name}")
    ax.legend(loc="best", fontsize=8)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_timeline(timeline: dict, path: str | Path) -> None:
    """Paper Table 2 over a log: fix quality, HDOP and the reliability signal against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(timeline["t"], dtype=float)
    fig, axes = plt.subplots(3, 1, figsize=(10, 6), sharex=True, constrained_layout=True)
    axes[0].step(t, timeline["quality"], where="post")
    axes[0].set_ylabel("GGA quality")
    axes[0].set_yticks([0, 1, 2, 4, 5])
    axes[1].plot(t, timeline["hdop"])
    axes[1].axhline(3.0, color="r", lw=0.8, ls="--", label="HDOP limit")
    axes[1].set_ylabel("HDOP")
    axes[1].legend(loc="upper right", fontsize=8)
    axes[2].step(t, np.asarray(timeline["reliable"], dtype=int), where="post", color="g")
    axes[2].set_ylabel("GPS reliable")
    axes[2].set_yticks([0, 1])
    axes[2].set_xlabel("t [s] from the first fix")
    fig.suptitle(f"GNSS reliability (paper Table 2): {Path(timeline['log']).name}")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)

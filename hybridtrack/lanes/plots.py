"""The picture of the paper's Fig. 9: the top view with lane pixels, fits and the vision path,
and the same projected back onto the camera image."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hybridtrack.lanes.pipeline import LANE_NAMES, LaneProcessor, LaneResult  # noqa: E402

LANE_COLORS = {1: "tab:purple", 2: "tab:blue", 3: "tab:orange", 4: "tab:green"}


def plot_lanes(labels: np.ndarray, result: LaneResult, processor: LaneProcessor, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tv, cam = processor.topview, processor.camera
    top = processor.erode(processor.warp(labels))
    fig, (ax_top, ax_img) = plt.subplots(1, 2, figsize=(15, 5.5), gridspec_kw={"width_ratios": [1, 2.4]})
    ax_top.imshow(np.zeros_like(top), cmap="gray", vmin=0, vmax=1)
    for lab, color in LANE_COLORS.items():
        v, u = np.nonzero(top == lab)
        ax_top.scatter(u, v, s=1, color=color, alpha=0.5)
    for lane in result.lanes:
        if lane.present:
            uv = tv.to_pixels(lane.points)
            ax_top.plot(uv[:, 0], uv[:, 1], color=LANE_COLORS[lane.label], lw=2,
                        label=f"{LANE_NAMES[lane.label]}: degree {lane.degree}, var {lane.variance:.2e} m^2")
    if result.path is not None:
        uv = tv.to_pixels(result.path)
        ax_top.plot(uv[:, 0], uv[:, 1], "w.-", lw=1.5, ms=4, label=f"vision path ({result.source})")
    ax_top.set_xlim(0, tv.size - 1)
    ax_top.set_ylim(tv.size - 1, 0)
    ax_top.set_title(f"top view; lane reliability {result.lane_reliability}")
    ax_top.legend(fontsize=7, loc="upper left")
    ax_top.set_xlabel("u [px]")
    ax_top.set_ylabel("v [px]")

    shown = np.zeros((*labels.shape, 3))
    for lab, color in LANE_COLORS.items():
        shown[labels == lab] = matplotlib.colors.to_rgb(color)
    ax_img.imshow(shown)
    for lane in result.lanes:
        if lane.present:
            uv = cam.ground_to_image(lane.points)
            ax_img.plot(uv[:, 0], uv[:, 1], color="white", lw=1.2)
    if result.path is not None:
        seen = result.path[result.path[:, 0] > cam.x + 1.0]
        uv = cam.ground_to_image(seen)
        ax_img.plot(uv[:, 0], uv[:, 1], "y.-", lw=1.5, ms=4)
    ax_img.set_xlim(0, cam.width - 1)
    ax_img.set_ylim(cam.height - 1, 0)
    ax_img.set_title("camera image: segmentation, fitted lanes (white), vision path (yellow)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path

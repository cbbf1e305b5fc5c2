"""Tables a person can read (rich)."""

from __future__ import annotations

from rich.markup import escape
from rich.table import Table

COLUMNS = (
    ("success", "Success", None),
    ("rmse_lateral_m", "RMSE lat [m]", 3),
    ("rmse_longitudinal_m", "RMSE lon [m]", 3),
    ("distance_m", "Distance [m]", 3),
    ("rmse_yaw_deg", "RMSE yaw [deg]", 3),
    ("rmse_steer_deg", "RMSE steer [deg]", 3),
    ("rmse_steer_shadow_deg", "shadow steer [deg]", 3),
    ("max_cross_track_m", "max xte [m]", 3),
    ("peak_lat_accel_mps2", "peak a_y [m/s2]", 2),
    ("switches", "switches", None),
    ("step_time_us_median", "step [us]", 1),
)


def fmt(value, digits) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "O" if value else "X"
    if digits is None:
        return str(value)
    return f"{value:.{digits}f}"


def runs_table(records: list[dict], title: str = "") -> Table:
    table = Table(title=title or None, show_lines=False)
    table.add_column("Scene")
    table.add_column("Method")
    for _, header, _ in COLUMNS:
        table.add_column(escape(header), justify="right")
    last = None
    for rec in records:
        scene = rec["scenario"] if rec["scenario"] != last else ""
        if scene and last is not None:
            table.add_section()
        last = rec["scenario"]
        table.add_row(scene, rec["tracker"], *(fmt(rec.get(k), d) for k, _, d in COLUMNS))
    return table


PAPER_COLUMNS = (
    ("rmse_lateral_m", "RMSE lat [m]", 3),
    ("rmse_longitudinal_m", "RMSE lon [m]", 3),
    ("distance_m", "Distance [m]", 3),
    ("rmse_yaw_deg", "RMSE yaw [deg]", 3),
)


def _steer_cell(rec: dict) -> str:
    """RMSE(steer); for a failed run the shadow-mode value in parentheses, as the paper does."""
    if rec.get("success"):
        return fmt(rec.get("rmse_steer_deg"), 3)
    shadow = rec.get("rmse_steer_shadow_deg")
    return "-" if shadow is None else f"({shadow:.3f})"


def paper_table(records: list[dict], title: str = "") -> Table:
    """The paper's Tables 4-5 layout, with the paper's own numbers beside ours for its seven scenes."""
    from hybridtrack.metrics.paper import paper_result

    table = Table(title=title or None)
    table.add_column("Scene")
    table.add_column("Method")
    table.add_column("Success", justify="center")
    for _, header, _ in PAPER_COLUMNS:
        table.add_column(escape(header), justify="right")
    table.add_column(escape("RMSE steer [deg]"), justify="right")
    table.add_column("paper: Success", justify="center", style="dim")
    for _, header, _ in PAPER_COLUMNS:
        table.add_column(escape("paper " + header.split(" [")[0]), justify="right", style="dim")
    table.add_column("paper steer", justify="right", style="dim")
    last = None
    for rec in records:
        scene = rec["scenario"] if rec["scenario"] != last else ""
        if scene and last is not None:
            table.add_section()
        last = rec["scenario"]
        paper = paper_result(rec["scenario"], rec["tracker"])
        ours = [fmt(rec.get(k), d) for k, _, d in PAPER_COLUMNS]
        theirs = ([fmt(paper["success"], None)] + [fmt(paper[k], d) for k, _, d in PAPER_COLUMNS]
                  + [fmt(paper["rmse_steer_deg"], 3)]) if paper else [""] * 6
        table.add_row(scene, rec["tracker"], fmt(rec["success"], None), *ours, _steer_cell(rec), *theirs)
    return table


COMFORT_COLUMNS = (
    ("peak_lat_accel_mps2", "peak a_y [m/s2]", 2),
    ("rms_lat_jerk_mps3", "RMS jerk [m/s3]", 2),
    ("steer_rate_rms_deg_s", "steer rate RMS [deg/s]", 2),
    ("switches", "switches", None),
    ("max_switch_jump_deg", "largest jump at a switch [deg]", 3),
    ("max_cross_track_m", "max cross-track [m]", 3),
    ("step_time_us_median", "step [us]", 1),
)


def comfort_table(records: list[dict], title: str = "") -> Table:
    table = Table(title=title or None)
    table.add_column("Scene")
    table.add_column("Method")
    for _, header, _ in COMFORT_COLUMNS:
        table.add_column(escape(header), justify="right")
    last = None
    for rec in records:
        scene = rec["scenario"] if rec["scenario"] != last else ""
        if scene and last is not None:
            table.add_section()
        last = rec["scenario"]
        table.add_row(scene, rec["tracker"], *(fmt(rec.get(k), d) for k, _, d in COMFORT_COLUMNS))
    return table


SEED_COLUMNS = ("rmse_lateral_m", "distance_m", "rmse_steer_deg", "max_cross_track_m", "max_switch_jump_deg")


def seeds_table(records: list[dict], title: str = "") -> Table:
    """Over several seeds: success rate, and mean +- standard deviation of the successful runs."""
    import numpy as np

    groups: dict[tuple[str, str], list[dict]] = {}
    for rec in records:
        groups.setdefault((rec["scenario"], rec["tracker"]), []).append(rec)
    table = Table(title=title or None)
    table.add_column("Scene")
    table.add_column("Method")
    table.add_column("success", justify="right")
    for k in SEED_COLUMNS:
        table.add_column(escape(k), justify="right")
    last = None
    for (scene, tracker), recs in groups.items():
        if last is not None and scene != last:
            table.add_section()
        cells = []
        for k in SEED_COLUMNS:
            vals = np.array([r[k] for r in recs if r.get(k) is not None], dtype=float)
            cells.append("-" if not len(vals) else f"{vals.mean():.3f} +- {vals.std():.3f}")
        ok = sum(bool(r["success"]) for r in recs)
        table.add_row(scene if scene != last else "", tracker, f"{ok}/{len(recs)}", *cells)
        last = scene
    return table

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

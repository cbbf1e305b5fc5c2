"""Tables a person can read (rich): one row per run, grouped by scene."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from rich.markup import escape
from rich.table import Table

from hybridtrack.campaign.failures import CAUSES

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
PAPER_COLUMNS = (
    ("rmse_lateral_m", "RMSE lat [m]", 3),
    ("rmse_longitudinal_m", "RMSE lon [m]", 3),
    ("distance_m", "Distance [m]", 3),
    ("rmse_yaw_deg", "RMSE yaw [deg]", 3),
)
COMFORT_COLUMNS = (
    ("peak_lat_accel_mps2", "peak a_y [m/s2]", 2),
    ("rms_lat_jerk_mps3", "RMS jerk [m/s3]", 2),
    ("steer_rate_rms_deg_s", "steer rate RMS [deg/s]", 2),
    ("switches", "switches", None),
    ("max_switch_jump_deg", "largest jump at a switch [deg]", 3),
    ("max_cross_track_m", "max cross-track [m]", 3),
    ("step_time_us_median", "step [us]", 1),
)
SEED_COLUMNS = ("rmse_lateral_m", "distance_m", "rmse_steer_deg", "max_cross_track_m", "max_switch_jump_deg")


def fmt(value, digits) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "O" if value else "X"
    if digits is None:
        return str(value)
    return f"{value:.{digits}f}"


def _by_scene(headers: list[tuple[str, str]], rows: list[tuple[str, str, list[str]]], title: str) -> Table:
    """A table of (scene, method, cells) rows; headers are (text, justify); a section per scene."""
    table = Table(title=title or None)
    table.add_column("Scene")
    table.add_column("Method")
    for text, justify in headers:
        table.add_column(escape(text), justify=justify)
    last = None
    for scene, method, cells in rows:
        if last is not None and scene != last:
            table.add_section()
        table.add_row(scene if scene != last else "", method, *cells)
        last = scene
    return table


def _simple(columns, records: list[dict], title: str, cells: Callable[[dict], list[str]] | None = None) -> Table:
    cells = cells or (lambda rec: [fmt(rec.get(k), d) for k, _, d in columns])
    return _by_scene([(h, "right") for _, h, _ in columns], [(r["scenario"], r["tracker"], cells(r)) for r in records],
                     title)


def runs_table(records: list[dict], title: str = "") -> Table:
    return _simple(COLUMNS, records, title)


def comfort_table(records: list[dict], title: str = "") -> Table:
    return _simple(COMFORT_COLUMNS, records, title)


def _steer_cell(rec: dict) -> str:
    """RMSE(steer); for a failed run the shadow-mode value in parentheses, as the paper does."""
    if rec.get("success"):
        return fmt(rec.get("rmse_steer_deg"), 3)
    shadow = rec.get("rmse_steer_shadow_deg")
    return "-" if shadow is None else f"({shadow:.3f})"


def paper_table(records: list[dict], title: str = "") -> Table:
    """The paper's Tables 4-5 layout, with the paper's own numbers beside ours for its seven scenes."""
    from hybridtrack.metrics.paper import paper_result

    headers = [("Success", "center"), *((h, "right") for _, h, _ in PAPER_COLUMNS), ("RMSE steer [deg]", "right"),
               ("paper: Success", "center"), *(("paper " + h.split(" [")[0], "right") for _, h, _ in PAPER_COLUMNS),
               ("paper steer", "right")]
    rows = []
    for rec in records:
        paper = paper_result(rec["scenario"], rec["tracker"])
        theirs = ([fmt(paper["success"], None), *(fmt(paper[k], d) for k, _, d in PAPER_COLUMNS),
                   fmt(paper["rmse_steer_deg"], 3)] if paper else [""] * 6)
        ours = [fmt(rec["success"], None), *(fmt(rec.get(k), d) for k, _, d in PAPER_COLUMNS), _steer_cell(rec)]
        rows.append((rec["scenario"], rec["tracker"], ours + theirs))
    return _by_scene(headers, rows, title)


def seeds_table(records: list[dict], title: str = "") -> Table:
    """Over several seeds: success rate, and mean +- standard deviation of the successful runs."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for rec in records:
        groups.setdefault((rec["scenario"], rec["tracker"]), []).append(rec)
    rows = []
    for (scene, tracker), recs in groups.items():
        cells = [f"{sum(bool(r['success']) for r in recs)}/{len(recs)}"]
        for k in SEED_COLUMNS:
            vals = np.array([r[k] for r in recs if r.get(k) is not None], dtype=float)
            d = 4 if k == "rmse_steer_deg" else 3  # the hybrids differ at the 0.001 deg level
            cells.append("-" if not len(vals) else f"{vals.mean():.{d}f} +- {vals.std():.{d}f}")
        rows.append((scene, tracker, cells))
    return _by_scene([("success", "right"), *((k, "right") for k in SEED_COLUMNS)], rows, title)


def comparison_table(rows: list[dict], title: str = "") -> Table:
    """``metrics.compare`` as a table: per scene, the tracker against the baseline (paired runs)."""
    if not rows:
        return Table(title=title or None)
    t, b = rows[0]["tracker"], rows[0]["baseline"]
    table = Table(title=title or None, caption=f"each pair of columns: {t} / {b}; steer = RMSE(steer), "
                  f"difference = {t} - {b}, jump = largest steering jump at a switch")
    for text in ("Scene", "runs", "success", "steer [deg]", "", "difference [deg]", "no worse in", "jump [deg]", "",
                 "switches"):
        table.add_column(escape(text), justify="left" if text == "Scene" else "right")
    for r in rows:
        n = len(r["seeds"])
        diff = fmt(r["rmse_steer_diff_deg"], 4)
        if r["rmse_steer_diff_se_deg"] is not None:
            diff += f" +- {r['rmse_steer_diff_se_deg']:.4f}"
        table.add_row(r["scenario"], str(n), f"{r['success']}/{n}  {r['baseline_success']}/{n}",
                      fmt(r["rmse_steer_deg"], 4), fmt(r["baseline_rmse_steer_deg"], 4), diff,
                      f"{r['steer_no_worse_runs']}/{r['paired_runs']}", fmt(r["max_switch_jump_deg"], 3),
                      fmt(r["baseline_max_switch_jump_deg"], 3), f"{r['switches']}  {r['baseline_switches']}")
    return table


def _pct(rate: dict) -> tuple[str, str]:
    if not rate or not rate["runs"]:
        return "-", "-"
    lo, hi = rate["wilson95"]
    share = f"{rate['successes']}/{rate['runs']} ({100 * rate['success_rate']:.1f} %)"
    return share, f"{100 * lo:.1f}-{100 * hi:.1f} %"


def campaign_tables(summary: dict, trackers: list[str]) -> list[Table]:
    """A campaign's summary: success per tracker (all drives and the drives the reference
    completes), the best-single-tracker bound with each hybrid's misses (where the campaign has a
    single tracker and a hybrid), and the failure causes."""
    ref_ok = summary.get("reference_ok")
    t1 = Table(title=f"Success: {summary['drives']} drives ({summary['roads']} roads x noise seeds {summary['seeds']})")
    for text in ("tracker", "every drive", "Wilson 95 %", "drives the reference completes", "Wilson 95 %", "errors"):
        t1.add_column(text, justify="left" if text == "tracker" else "right")
    for t in trackers:
        t1.add_row(t, *_pct(summary[t]), *(_pct(ref_ok[t]) if ref_ok else ("-", "-")), str(summary[t]["errors"]))
    best = summary["best_single"]
    tables = [t1]
    if best["singles"] and any(h in best for h in trackers):  # the bound means something only then
        tables.append(_bound_table(best, trackers))
    causes = summary["causes"]
    seen = {c for t in trackers for c in causes.get(t, {})}
    names = [c for c in CAUSES if c in seen] + sorted(seen.difference(CAUSES))  # in the order of the rules
    t3 = Table(title="Failure causes (runs; docs/campaign.md)")
    t3.add_column("cause")
    for t in trackers:
        t3.add_column(t, justify="right")
    for c in names:
        t3.add_row(c, *(str(causes.get(t, {}).get(c, 0)) for t in trackers))
    return [*tables, t3]


def _bound_table(best: dict, trackers: list[str]) -> Table:
    """The best-single-tracker bound and, per hybrid, the drives of it that the hybrid missed."""
    t2 = Table(title=f"Best single tracker bound: {best['drives']} drives where one of {', '.join(best['singles'])} "
               "succeeds")
    for text in ("hybrid", "succeeds on the bound", "Wilson 95 %", "missed (road / seed)"):
        t2.add_column(text, justify="left" if text in ("hybrid", "missed (road / seed)") else "right")
    for h in (k for k in trackers if k in best):
        missed = best[h]["missed"]
        names = ", ".join(f"{m['scenario']}/{m['seed']}" for m in missed[:8]) + (" ..." if len(missed) > 8 else "")
        t2.add_row(h, *_pct(best[h]), names or "none")
    return t2


def replay_table(result) -> Table:
    """One row per tracker asked for: its commands, cycles without one and the share with one;
    against the driven steering on its cycles with a command, RMSE(steer) and the mean (command -
    driven), and on those same cycles the RMSE of the two baselines, zero steering and the map's
    curvature steering; its switches. A tracker not run has its row with what it lacks; an empty
    column says why in the note or the caption (no driven steering topic, no map)."""
    table = Table(title=f"replay of {escape(result.bag)} ({result.ticks} control instants"
                  + (f", map of {escape(result.scenario)})" if result.scenario else ")"))
    cols = ("tracker", "commands", "no command", "with a command [%]", "RMSE steer vs driven [deg]",
            "mean command - driven [deg]", "zero steering RMSE [deg]", "map curvature RMSE [deg]", "switches", "note")
    for col in cols:
        table.add_column(escape(col), justify="left" if col in ("tracker", "note") else "right")

    def deg(value, digits: int = 3, sign: bool = False) -> str:
        return "-" if value is None else f"{value:+.{digits}f}" if sign else f"{value:.{digits}f}"

    driven = bool(len(result.driven[0]))
    for name in [*result.traces, *(n for n in result.not_run if n not in result.traces)]:
        if name in result.not_run:
            table.add_row(escape(name), *["-"] * 8, escape(f"not run: {result.not_run[name]}"))
            continue
        steer = np.asarray(result.traces[name].steer, dtype=float)
        cmp = result.comparison(name) or {}
        base = cmp.get("baselines") or {}
        curv = base.get("curvature") or {}
        note = [result.notes[name]] if name in result.notes else []
        why = result.empty_because(name)
        if why is not None and driven:  # (no driven steering at all: the caption says it once)
            note.append(why)
        if cmp and curv.get("cycles", 0) < cmp["cycles"] and result.curvature_missing is None:
            note.append(f"curvature baseline on {curv.get('cycles', 0)} of {cmp['cycles']} cycles (the rest off the "
                        "map or without a fresh fix)")
        table.add_row(escape(name), str(int(np.isfinite(steer).sum())), str(int((~np.isfinite(steer)).sum())),
                      f"{100 * np.isfinite(steer).mean():.1f}" if len(steer) else "-",
                      deg(cmp.get("rmse_steer_vs_driven_deg")), deg(cmp.get("mean_command_minus_driven_deg"), 4, True),
                      deg((base.get("zero") or {}).get("rmse_steer_vs_driven_deg")),
                      deg(curv.get("rmse_steer_vs_driven_deg")), str(len(result.switches.get(name, []))),
                      escape("; ".join(note)))
    caption = []
    if not driven:
        caption.append(f"RMSE, mean and baselines empty: {result.driven_missing}")
    elif result.curvature_missing:
        caption.append(f"map curvature baseline empty: {result.curvature_missing}")
    if caption:
        table.caption = escape("; ".join(caption))
    return table


def faults_tables(summary: dict) -> list[Table]:
    """A fault campaign's summary: outcomes per tracker and intensity, then per fault kind."""
    trackers = summary["trackers"]

    def cell(rates: dict, outcome: str) -> str:
        o = rates[outcome]
        lo, hi = o["wilson95"]
        return f"{100 * (o['rate'] or 0.0):.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"

    t1 = Table(title="Fault runs: outcome rates [Wilson 95 %]")
    for text in ("tracker", "intensity", "runs", "in lane", "safe stop", "left lane", "left lane without a stop",
                 "errors"):
        t1.add_column(text, justify="left" if text in ("tracker", "intensity") else "right")
    for t in trackers:
        for inten, rates in summary[t]["by_intensity"].items():
            t1.add_row(t, inten, str(rates["runs"]), cell(rates, "in_lane"), cell(rates, "safe_stop"),
                       cell(rates, "left_lane"), str(rates["left_lane_without_stop"]), str(rates["errors"]))
    kinds = list(dict.fromkeys(k for t in trackers for k in summary[t]["by_kind"]))
    t2 = Table(title="In lane and completed, by fault kind (runs whose schedule has it)")
    t2.add_column("fault kind")
    for t in trackers:
        t2.add_column(t, justify="right")
    for k in kinds:
        row = []
        for t in trackers:
            r = summary[t]["by_kind"].get(k)
            row.append("-" if r is None else f"{100 * (r['in_lane']['rate'] or 0.0):.0f} % of {r['runs']}")
        t2.add_row(k, *row)
    return [t1, t2]

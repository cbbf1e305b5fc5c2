"""``hybridtrack``: scenarios, sim, bench (SPEC section 10)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from hybridtrack.errors import HybridtrackError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Hybrid-tracker path tracking: simulate and benchmark the paper's system.")
console = Console()
if not console.is_terminal:  # piped or captured: do not fold the tables to 80 columns
    console = Console(width=200)
err_console = Console(stderr=True)


def _write_json(path: Path | None, obj) -> None:
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=2, allow_nan=False) + "\n", encoding="utf-8")


@app.command()
def scenarios() -> None:
    """List the built-in scenario names, one a line."""
    from hybridtrack.maps.scenario import builtin_names

    for name in builtin_names():
        print(name)


@app.command()
def sim(
    scenario: Annotated[str, typer.Argument(help="built-in scenario name or path of a scenario file")],
    tracker: Annotated[str, typer.Option(help="tracker name (see `hybridtrack bench --help`)")] = "reference",
    seed: Annotated[int, typer.Option(help="seed of every noise source")] = 0,
    perception: Annotated[str, typer.Option(help="oracle | enet")] = "oracle",
    json_path: Annotated[Path | None, typer.Option("--json", help="write the run's JSON object here")] = None,
    plot: Annotated[Path | None, typer.Option(help="write a PNG of the run here")] = None,
) -> None:
    """Run one tracker on one scenario in closed loop (and the reference driver it is judged against)."""
    from hybridtrack.cli.tables import runs_table
    from hybridtrack.sim.runner import run_one

    record, _ = run_one(scenario, tracker, seed, perception, plot)
    console.print(runs_table([record]))
    if not record["success"]:
        console.print(f"[red]failed:[/red] {record['failure_reason']}")
    _write_json(json_path, record)


@app.command()
def bench(
    scenario: Annotated[list[str] | None, typer.Option(help="scenario (repeatable); default: all built-ins")] = None,
    tracker: Annotated[list[str] | None, typer.Option(help="tracker (repeatable); default: all")] = None,
    seed: Annotated[int, typer.Option(help="seed of every noise source")] = 0,
    seeds: Annotated[int, typer.Option(help="repeat every run over seeds seed .. seed + N - 1")] = 1,
    perception: Annotated[str, typer.Option(help="oracle | enet")] = "oracle",
    json_path: Annotated[Path | None, typer.Option("--json", help='write {"runs": [...]} here')] = None,
    plots: Annotated[Path | None, typer.Option(help="write one PNG per scenario into this folder")] = None,
    workers: Annotated[int, typer.Option(help="processes (default: both cores)")] = 2,
) -> None:
    """The paper's benchmark: every tracker on every scenario, in the paper's table layout."""
    from hybridtrack.cli.tables import comfort_table, paper_table, seeds_table
    from hybridtrack.maps.scenario import builtin_names
    from hybridtrack.sim.runner import run_bench
    from hybridtrack.trackers.base import tracker_names

    scenarios_ = scenario or builtin_names()
    trackers_ = tracker or tracker_names()
    if seeds < 1:
        raise HybridtrackError("--seeds must be at least 1")
    records: list[dict] = []
    with Progress(TextColumn("[bold]bench"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  TextColumn("{task.description}"), console=err_console, transient=True) as bar:
        task = bar.add_task("", total=None)
        for k in range(seeds):
            def progress(done: int, total: int, what: str, k=k) -> None:
                bar.update(task, completed=k * total + done, total=seeds * total,
                           description=f"seed {seed + k}: {what}")

            plot_dir = plots if k == 0 else None  # pictures of the first seed
            records += run_bench(scenarios_, trackers_, seed + k, perception, workers, plot_dir, progress)
    if seeds == 1:
        title = (f"Tracking and stability, the paper's layout (seed {seed}, perception {perception}); "
                 "(x) = shadow-mode RMSE(steer) of a failed run")
        console.print(paper_table(records, title=title))
        console.print(comfort_table(records, title="Comfort and switching"))
    else:
        console.print(seeds_table(records, title=f"{seeds} seeds from {seed}: success rate, mean +- std"))
    failed = [r for r in records if not r["success"]]
    for r in failed:
        console.print(f"[red]{r['scenario']} / {r['tracker']}:[/red] {r['failure_reason']}")
    _write_json(json_path, {"runs": records})
    if plots is not None:
        console.print(f"plots written to {plots}/")


lanes_app = typer.Typer(no_args_is_help=True, help="The lane pipeline: process a label image, benchmark it.")
app.add_typer(lanes_app, name="lanes")


@lanes_app.command("process")
def lanes_process(
    image: Annotated[Path, typer.Argument(help="CULane-style label PNG (0 background, 1..4 lanes), 1640 x 590")],
    json_path: Annotated[Path | None, typer.Option("--json", help="write path, lane_reliability, lanes here")] = None,
    plot: Annotated[Path | None, typer.Option(help="write the top-view / camera picture (paper Fig. 9) here")] = None,
) -> None:
    """Run the lane pipeline on one label image: vision path, lane reliability, per-lane fits."""
    from rich.table import Table

    from hybridtrack.lanes.io import read_label_png
    from hybridtrack.lanes.pipeline import LANE_NAMES, LaneProcessor
    from hybridtrack.sensors.camera import CameraModel
    from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

    labels = read_label_png(image)
    proc = LaneProcessor(CameraModel.from_vehicle(IONIQ_ELECTRIC_2020))
    res = proc.process(labels)
    table = Table(title=f"{image}: path from {res.source}, lane reliability {res.lane_reliability}")
    for col in ("lane", "present", "degree", "variance \\[m2]", "pixels", "span \\[m]", "note"):
        table.add_column(col)
    for lane in res.lanes:
        span = f"{lane.span[0]:.1f}-{lane.span[1]:.1f}" if lane.span else "-"
        table.add_row(LANE_NAMES[lane.label], "yes" if lane.present else "no", str(lane.degree or "-"),
                      f"{lane.variance:.2e}" if lane.variance is not None else "-", str(lane.pixels), span, lane.reason)
    console.print(table)
    if res.offset_at_vehicle is not None:
        console.print(f"lateral offset of the path at the vehicle: {res.offset_at_vehicle:+.3f} m")
    _write_json(json_path, res.as_dict())
    if plot is not None:
        from hybridtrack.lanes.plots import plot_lanes

        plot_lanes(labels, res, proc, plot)


@lanes_app.command("bench")
def lanes_bench(
    frames: Annotated[int, typer.Option(help="oracle frames from the built-in scenarios")] = 300,
    seed: Annotated[int, typer.Option(help="seed of the poses and fault models")] = 0,
    json_path: Annotated[Path | None, typer.Option("--json", help="write frames, median_ms, p99_ms, stages")] = None,
) -> None:
    """Time every stage of the lane pipeline (one core's worth of work per frame)."""
    from rich.table import Table

    from hybridtrack.lanes.bench import run_lane_bench

    if frames < 1:
        raise HybridtrackError("--frames must be at least 1")
    with Progress(TextColumn("[bold]lanes bench"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=err_console, transient=True) as bar:
        task = bar.add_task("", total=frames)
        out = run_lane_bench(frames, seed, lambda done, total: bar.update(task, completed=done, total=total))
    table = Table(title=f"lane pipeline on {out['frames']} oracle frames (1640 x 590 -> 300 x 300)")
    table.add_column("stage")
    table.add_column("median \\[ms]", justify="right")
    table.add_column("p99 \\[ms]", justify="right")
    for stage, v in out["stages"].items():
        table.add_row(stage, f"{v['median_ms']:.3f}", f"{v['p99_ms']:.3f}")
    console.print(table)
    console.print(out["note"])
    _write_json(json_path, out)


@lanes_app.command("frame")
def lanes_frame(
    scenario: Annotated[str, typer.Argument(help="built-in scenario name or scenario file")],
    station: Annotated[float, typer.Option(help="station of the rear axle on the ideal path [m]")] = 30.0,
    lateral: Annotated[float, typer.Option(help="offset from the ideal path [m], + left")] = 0.0,
    out: Annotated[Path, typer.Option(help="where to write the label PNG")] = Path("frame.png"),
) -> None:
    """Render the oracle segmentation (CULane label PNG) the camera sees at a station of a scenario."""
    import math

    from hybridtrack.lanes.io import write_label_png
    from hybridtrack.maps.scenario import load_scenario
    from hybridtrack.sensors.camera import CameraModel, OracleSegmenter
    from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

    sc = load_scenario(scenario)
    hd = sc.hdmap
    if not 0.0 <= station <= hd.length:
        raise HybridtrackError(f"--station must be within 0..{hd.length:.1f} m for {sc.name}")
    r, i = hd.route, hd.index(station)
    seg = OracleSegmenter(CameraModel.from_vehicle(IONIQ_ELECTRIC_2020), hd)
    x, y = r.x[i] - lateral * math.sin(r.yaw[i]), r.y[i] + lateral * math.cos(r.yaw[i])
    frame = seg.render(0.0, x, y, float(r.yaw[i]), station, lateral)
    write_label_png(out, frame.labels)
    console.print(f"{out}: {frame.lines_visible} lane lines in view")


def main() -> None:
    try:
        app()
    except HybridtrackError as exc:
        err_console.print(f"[red]error:[/red] {exc}", highlight=False)
        sys.exit(2)
    except OSError as exc:
        err_console.print(f"[red]error:[/red] {exc}", highlight=False)
        sys.exit(2)


if __name__ == "__main__":
    main()

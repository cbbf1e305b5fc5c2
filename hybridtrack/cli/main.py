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
    perception: Annotated[str, typer.Option(help="oracle | enet")] = "oracle",
    json_path: Annotated[Path | None, typer.Option("--json", help='write {"runs": [...]} here')] = None,
    plots: Annotated[Path | None, typer.Option(help="write one PNG per scenario into this folder")] = None,
    workers: Annotated[int, typer.Option(help="processes (default: both cores)")] = 2,
) -> None:
    """The paper's benchmark: every tracker on every scenario, in the paper's table layout."""
    from hybridtrack.cli.tables import runs_table
    from hybridtrack.maps.scenario import builtin_names
    from hybridtrack.sim.runner import run_bench
    from hybridtrack.trackers.base import tracker_names

    scenarios_ = scenario or builtin_names()
    trackers_ = tracker or tracker_names()
    with Progress(TextColumn("[bold]bench"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  TextColumn("{task.description}"), console=err_console, transient=True) as bar:
        task = bar.add_task("", total=None)

        def progress(done: int, total: int, what: str) -> None:
            bar.update(task, completed=done, total=total, description=what)

        records = run_bench(scenarios_, trackers_, seed, perception, workers, plots, progress)
    console.print(runs_table(records, title=f"hybridtrack bench (seed {seed}, perception {perception})"))
    failed = [r for r in records if not r["success"]]
    for r in failed:
        console.print(f"[red]{r['scenario']} / {r['tracker']}:[/red] {r['failure_reason']}")
    _write_json(json_path, {"runs": records})
    if plots is not None:
        console.print(f"plots written to {plots}/")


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

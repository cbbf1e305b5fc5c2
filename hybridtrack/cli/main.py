"""``hybridtrack``: scenarios, sim, bench, maps, roads, campaign, faults, lanes (SPEC section 10)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from hybridtrack.errors import HybridtrackError, check_count
from hybridtrack.scale.executor import check_executor, make_executor

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Hybrid-tracker path tracking: simulate and benchmark the paper's system.")
console = Console()
if not console.is_terminal:  # piped or captured: do not fold the tables to 80 columns
    console = Console(width=200)
err_console = Console(stderr=True)
if not err_console.is_terminal:  # errors in logs stay on one line
    err_console = Console(stderr=True, width=200)


class Bar(Progress):
    """rich's progress bar for long work, named ``label``, on stderr. Where stderr is no terminal (a
    log file, ``nohup``) rich draws nothing until the end, so there a line is written each time
    another tenth of a task's work is done."""

    def __init__(self, label: str, *columns, transient: bool = True):
        columns = columns or (TextColumn("{task.description}"),)
        super().__init__(TextColumn(f"[bold]{label}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                         *columns, console=err_console, transient=transient)
        self.label, self._tenths = label, {}

    def update(self, task_id, **fields) -> None:
        super().update(task_id, **fields)
        self._log(task_id)

    def advance(self, task_id, advance: float = 1) -> None:
        super().advance(task_id, advance)
        self._log(task_id)

    def _log(self, task_id) -> None:
        if self.console.is_terminal:
            return
        task = next(t for t in self.tasks if t.id == task_id)
        if task.total and task.completed:
            tenth = int(10 * task.completed / task.total)
            if tenth > self._tenths.get(task_id, 0):
                self._tenths[task_id] = tenth
                done = f"{task.completed:.0f}/{task.total:.0f} after {task.elapsed or 0:.0f} s"
                self.console.print(f"{self.label}: {done} {task.description}", highlight=False, markup=False)


def _map_scenario(scenario: str | None, map_file: Path | None, route: str | None, need: bool = True):
    """The scenario the options name: a name or file, or a route through a Lanelet2 map (its notes
    printed; without --route, the map's one route where it has one: LaneletMap.single_route);
    None when neither is given and ``need`` is False."""
    if map_file is None and route is None:
        if scenario is None and need:
            raise HybridtrackError("give a scenario (a built-in name or a file), or --map FILE.osm [--route "
                                   "FROM_ID:TO_ID]")
        return scenario
    if scenario is not None:
        raise HybridtrackError("give a scenario or --map (with --route), not both")
    if map_file is None:
        raise HybridtrackError("--route FROM_ID:TO_ID is a route through --map FILE.osm: give the map")
    from hybridtrack.maps.scenario import lanelet_scenario, parse_route

    def bad(problem: str):
        raise HybridtrackError(f"--route: {problem}")

    if route is None:
        from hybridtrack.maps.lanelet import load_lanelet_map

        ids = load_lanelet_map(map_file).single_route()
        err_console.print(f"map: its one route, {ids[0]}:{ids[1]}", style="dim", highlight=False)
    else:
        ids = parse_route(route, bad)
    sc = lanelet_scenario(map_file, *ids)
    for note in sc.notes:
        err_console.print(f"map: {escape(note)}", style="dim", highlight=False)
    return sc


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


VehicleOption = Annotated[str | None, typer.Option(
    "--vehicle", help="the car: a shipped vehicle's name (`hybridtrack vehicles`) or a vehicle file (YAML); default: "
                      "the Ioniq")]


def _vehicle(spec: str | None):
    """The VehicleParams ``--vehicle`` names (None: the Ioniq)."""
    from hybridtrack.vehicle.files import load_vehicle

    return load_vehicle(spec)


@app.command()
def vehicles() -> None:
    """List the shipped vehicles: name, file, wheelbase, steering ratio, camera."""
    from rich.table import Table

    from hybridtrack.vehicle.files import DEFAULT_VEHICLE, camera_summary, load_vehicle, shipped_vehicles

    table = Table(title=f"shipped vehicles (--vehicle NAME or --vehicle FILE.yaml; default {DEFAULT_VEHICLE})")
    for col in ("name", "file", "wheelbase \\[m]", "steering ratio", "camera"):
        table.add_column(col)
    for name, path in shipped_vehicles().items():
        v = load_vehicle(name)
        table.add_row(name, str(path), f"{v.wheelbase:.3g}", f"{v.steering_ratio:g}", camera_summary(v))
    console.print(table)


@app.command()
def sim(
    scenario: Annotated[str | None, typer.Argument(
        help="built-in scenario name or path of a scenario file (or --map and --route)")] = None,
    map_file: Annotated[Path | None, typer.Option(
        "--map", help="a Lanelet2 map (OSM): drive a route through it")] = None,
    route: Annotated[str | None, typer.Option(help="FROM_ID:TO_ID, the lanelets the route through --map joins "
                                              "(default: the map's one route, where it has one)")] = None,
    tracker: Annotated[str, typer.Option(help="tracker name (see `hybridtrack bench --help`)")] = "reference",
    seed: Annotated[int, typer.Option(help="seed of every noise source")] = 0,
    perception: Annotated[str, typer.Option(help="oracle | enet")] = "oracle",
    json_path: Annotated[Path | None, typer.Option("--json", help="write the run's JSON object here")] = None,
    plot: Annotated[Path | None, typer.Option(help="write a PNG of the run here")] = None,
    record: Annotated[Path | None, typer.Option(
        help="write each drive as a ROS 2 bag (MCAP) into this folder (needs the bags extra)")] = None,
    live: Annotated[bool, typer.Option(help="stream the drive to Foxglove over WebSocket (needs the live extra)")
                    ] = False,
    live_port: Annotated[int, typer.Option(help="the live view's port on 127.0.0.1")] = 8765,
    live_rate: Annotated[float, typer.Option(help="the live drive's pace, x real time")] = 1.0,
    vehicle: VehicleOption = None,
) -> None:
    """Run one tracker on one scenario in closed loop (and the reference driver it is judged against)."""
    from hybridtrack.cli.tables import runs_table
    from hybridtrack.runs.reference import run_one

    check_count("--seed", seed, 0)
    car = _vehicle(vehicle)
    scenario = _map_scenario(scenario, map_file, route)
    sink = None
    if live:
        from hybridtrack.bags.live import LiveSink

        if not 0 < live_port < 65536 or live_rate <= 0:
            raise HybridtrackError(f"--live-port must be 1-65535 and --live-rate > 0, got {live_port}, {live_rate}")
        sink = LiveSink(port=live_port, rate=live_rate)
        sink.start()  # a port in use is said now, not after the reference drive
        console.print(f"live view: in Foxglove, open a connection to ws://127.0.0.1:{live_port} (the reference "
                      f"drives first, unrecorded; then the tracker's drive streams at {live_rate:g}x real time)")
    run, _ = run_one(scenario, tracker, seed, perception, plot, record, sink, vehicle=car)
    console.print(runs_table([run]))
    if not run["success"]:
        console.print(f"[red]failed:[/red] {run['failure_reason']}")
    if record is not None:
        from hybridtrack.bags import recording

        console.print(f"bag written: {recording(record, getattr(scenario, 'name', scenario), tracker, seed)[0].path}")
    _write_json(json_path, run)


@app.command()
def bench(
    scenario: Annotated[list[str] | None, typer.Option(help="scenario (repeatable); default: all built-ins")] = None,
    tracker: Annotated[list[str] | None, typer.Option(help="tracker (repeatable); default: all")] = None,
    seed: Annotated[int, typer.Option(help="seed of every noise source")] = 0,
    seeds: Annotated[int, typer.Option(help="repeat every run over seeds seed .. seed + N - 1")] = 1,
    perception: Annotated[str, typer.Option(help="oracle | enet")] = "oracle",
    json_path: Annotated[Path | None, typer.Option(
        "--json", help='write {"runs": [...]} here (and "comparison" when both hybrids run)')] = None,
    plots: Annotated[Path | None, typer.Option(help="write one PNG per scenario into this folder")] = None,
    workers: Annotated[int, typer.Option(help="processes (default: both cores)")] = 2,
    record: Annotated[Path | None, typer.Option(
        help="write each drive as a ROS 2 bag (MCAP) into this folder (needs the bags extra)")] = None,
    executor: Annotated[str, typer.Option(help="local (a process pool) | ray (a Ray instance or cluster)")] = "local",
    address: Annotated[str | None, typer.Option(help="with --executor ray: the cluster's head (host:port, or "
                                                "auto); without it a local Ray instance is started")] = None,
    vehicle: VehicleOption = None,
) -> None:
    """The paper's benchmark: every tracker on every scenario, in the paper's table layout."""
    from hybridtrack.cli.tables import comfort_table, comparison_table, paper_table, seeds_table
    from hybridtrack.maps.scenario import builtin_names
    from hybridtrack.metrics.compare import compare
    from hybridtrack.runs.reference import run_bench
    from hybridtrack.trackers.registry import BUILTINS

    scenarios_ = scenario or builtin_names()
    trackers_ = tracker or list(BUILTINS)
    check_count("--seed", seed, 0)
    check_count("--seeds", seeds)
    check_count("--workers", workers)
    check_executor(executor, address)
    car = _vehicle(vehicle)
    records: list[dict] = []
    with Bar("bench") as bar:
        task = bar.add_task("", total=None)
        for k in range(seeds):
            def progress(done: int, total: int, what: str, k=k) -> None:
                bar.update(task, completed=k * total + done, total=seeds * total,
                           description=f"seed {seed + k}: {what}")

            plot_dir = plots if k == 0 else None  # pictures of the first seed
            records += run_bench(scenarios_, trackers_, seed + k, perception, workers, plot_dir, progress, record,
                                 executor, address, vehicle=car)
    if seeds == 1:
        title = (f"Tracking and stability, the paper's layout (seed {seed}, perception {perception}); "
                 "(x) = shadow-mode RMSE(steer) of a failed run")
        console.print(paper_table(records, title=title))
        console.print(comfort_table(records, title="Comfort and switching"))
    else:
        console.print(seeds_table(records, title=f"{seeds} seeds from {seed}: success rate, mean +- std"))
    result: dict = {"runs": records}
    if "hybrid" in trackers_ and "hybrid-paper" in trackers_:
        result["comparison"] = compare(records, "hybrid", "hybrid-paper")
        console.print(comparison_table(result["comparison"], title="hybrid against hybrid-paper, run by run "
                                       "(difference: mean +- standard error over the seeds)"))
    failed = [r for r in records if not r["success"]]
    for r in failed:
        console.print(f"[red]{r['scenario']} / {r['tracker']}:[/red] {r['failure_reason']}")
    _write_json(json_path, result)
    if plots is not None:
        console.print(f"plots written to {plots}/")


@app.command()
def replay(
    log: Annotated[Path, typer.Argument(help="a ROS 2 bag (folder or .mcap), or a plain NMEA log")],
    tracker: Annotated[list[str] | None, typer.Option(help="tracker (repeatable); default: the bag's driver and "
                                                       "shadows")] = None,
    scenario: Annotated[str | None, typer.Option(help="the scenario whose map the GPS trackers follow")] = None,
    map_file: Annotated[Path | None, typer.Option("--map", help="or a Lanelet2 map ...")] = None,
    route: Annotated[str | None, typer.Option(help="... and the route through it, FROM_ID:TO_ID (default: the "
                                              "map's one route, where it has one)")] = None,
    perception: Annotated[str, typer.Option(help="oracle (label images) | enet")] = "oracle",
    topic: Annotated[list[str] | None, typer.Option(
        help="KEY=NAME: the topic to read for KEY where the bag has several of its type (keys: nmea, fix, imu, "
             "imu_rpy, labels, image, wheel, steering); each input is otherwise found by our name or its type")] = None,
    json_path: Annotated[Path | None, typer.Option("--json", help="write the commands and decisions here")] = None,
    plot: Annotated[Path | None, typer.Option(help="write a PNG here")] = None,
    out: Annotated[Path | None, typer.Option(help="write the commands and decisions as a bag here")] = None,
    vehicle: VehicleOption = None,
) -> None:
    """Run trackers and the observer open loop on a recorded drive (each tracker's RMSE(steer)
    against the driven steering), or plot the GNSS reliability timeline of an NMEA log."""
    from hybridtrack.bags.replay import KEYS

    if log.is_file() and log.suffix not in (".mcap", ".db3"):  # a plain NMEA log
        from hybridtrack.bags.nmea_log import reliability_timeline

        extra = [opt for opt, v in (("--tracker", tracker), ("--scenario", scenario), ("--map", map_file),
                                    ("--route", route), ("--topic", topic), ("--out", out)) if v]
        if extra:
            raise HybridtrackError(f"{log} is an NMEA log: it replays as a GNSS timeline, without {', '.join(extra)}")
        timeline = reliability_timeline(log, plot)
        console.print(f"{log}: {timeline['fixes']} fixes, {timeline['rejected']} lines rejected, "
                      f"{timeline['times_not_increasing']} times not increasing, {len(timeline['gaps'])} gaps "
                      f"without fixes; GPS reliable {100 * timeline['reliable_fraction']:.1f} % of fixes, "
                      f"{len(timeline['outages'])} outages (longest {timeline['longest_outage_s']:.1f} s); "
                      f"qualities {timeline['qualities']}")
        _write_json(json_path, timeline)
        return
    from hybridtrack.bags.replay import replay as run_replay
    from hybridtrack.cli.tables import replay_table

    choose: dict[str, str] = {}
    for item in topic or []:
        key, _, name = item.partition("=")
        if key not in KEYS or not name:
            raise HybridtrackError(f"--topic must be KEY=NAME with KEY one of {', '.join(KEYS)}, got {item!r}")
        choose[key] = name
    sc = _map_scenario(scenario, map_file, route, need=False)
    result = run_replay(log, tracker, sc, perception, choose=choose,
                        vehicle=_vehicle(vehicle) if vehicle is not None else None)
    console.print(replay_table(result))
    console.print(f"vehicle: {result.vehicle}" + (f" [yellow]({result.vehicle_note})[/yellow]"
                                                  if result.vehicle_note else ""))
    for kind, n in result.counts.items():
        if n:
            console.print(f"[yellow]{kind}:[/yellow] {n}")
    for name, err in result.errors.items():
        console.print(f"[red]{name} raised:[/red] {err}")
    _write_json(json_path, result.as_dict())
    if out is not None:
        result.write_bag(out)
    if plot is not None:
        from hybridtrack.bags.plots import plot_replay

        plot_replay(result, plot)


maps_app = typer.Typer(no_args_is_help=True, help="HD maps: a Lanelet2 map's contents, a scenario as a Lanelet2 map.")
app.add_typer(maps_app, name="maps")


@maps_app.command("info")
def maps_info(
    osm: Annotated[Path, typer.Argument(help="a Lanelet2 map (OSM XML)")],
    route: Annotated[str | None, typer.Option(help="FROM_ID:TO_ID: also route and build its HD map")] = None,
) -> None:
    """Load a Lanelet2 map (and a route through it): what it holds, what was dropped, how long it took."""
    import time

    from hybridtrack.maps.lanelet import load_lanelet_map, route_hdmap
    from hybridtrack.maps.scenario import parse_route

    t0 = time.perf_counter()
    m = load_lanelet_map(osm)
    t_load = time.perf_counter() - t0
    layer = m.lmap.laneletLayer
    passable = sum(1 for ll in layer if m.rules.canPass(ll))
    console.print(f"{osm}: {len(layer)} lanelets ({passable} a vehicle may use), "
                  f"{len(m.lmap.regulatoryElementLayer)} regulatory elements, frame {m.frame}, UTM zone "
                  f"{m.utm_zone}; loaded in {t_load:.2f} s")
    if route is None:  # where routes start and end, to choose --route from (or the one route)
        from hybridtrack.errors import MapError

        try:
            first, last = m.single_route()
            console.print(f"its one route: {first}:{last} (--route may be left out)")
        except MapError as exc:
            console.print(f"[dim]{escape(str(exc))}[/dim]")
    if route is not None:
        def bad(problem: str):
            raise HybridtrackError(f"--route: {problem}")

        t0 = time.perf_counter()
        lanelets = m.route(*parse_route(route, bad))
        hd, notes = route_hdmap(m, lanelets)
        t_route = time.perf_counter() - t0
        tags = ", ".join(f"{t} {v.sum() * 0.1:.0f} m" for t, v in hd.tags.items() if v.any()) or "none"
        console.print(f"route {route}: {len(lanelets)} lanelets, {hd.length:.1f} m, {len(hd.boundaries)} lines, "
                      f"tags: {tags}; routed and built in {t_route:.2f} s (with the load: {t_load + t_route:.2f} s)")
        m.notes += notes
    for note in m.notes:
        console.print(f"[dim]{note}[/dim]")


@maps_app.command("export")
def maps_export(
    scenario: Annotated[str, typer.Argument(help="built-in scenario name or path of a scenario file")],
    osm: Annotated[Path, typer.Option("--osm", help="write the Lanelet2 map (OSM XML) here")],
) -> None:
    """Write a scenario's HD map as a Lanelet2 map, and beside it a scenario file that drives its
    route with the scenario's GNSS zones and start."""
    import yaml

    from hybridtrack.maps.lanelet import export_osm
    from hybridtrack.maps.scenario import load_scenario

    sc = load_scenario(scenario)
    first, last = export_osm(sc, osm)
    st = sc.start
    data = {"name": f"{sc.name}-lanelet2", "description": f"{sc.name} exported as a Lanelet2 map",
            "map": {"file": osm.name, "route": f"{first}:{last}"},
            "gnss": [{"from": z.start, "to": z.end, "quality": z.quality, "hdop": z.hdop, "drift": z.drift,
                      "freeze": z.freeze} for z in sc.gnss_zones],
            "start": {"s": st.s, "lateral": st.lateral, "yaw_deg": float(np.degrees(st.yaw)),
                      **({"kmh": st.speed * 3.6} if st.speed is not None else {})}}
    companion = osm.with_suffix(".yaml")
    companion.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    console.print(f"{osm}: route {first}:{last}; scenario file {companion}")


@maps_app.command("from-track")
def maps_from_track(
    log: Annotated[Path, typer.Argument(help="a recorded drive: a ROS 2 bag (folder or .mcap) with NavSatFix or "
                                        "NMEA fixes, or a plain NMEA log")],
    out: Annotated[Path, typer.Option(help="write the Lanelet2 map (OSM XML) here")],
    width: Annotated[float, typer.Option(help="lane width [m]")] = 3.5,
    smoothing: Annotated[float, typer.Option(help="the smoothing's cutoff wavelength [m]: a wiggle this long keeps "
                                             "half its amplitude")] = 40.0,
    marking: Annotated[str, typer.Option(help="paint of the lane's lines (the track does not say): dashed | solid | "
                                         "none")] = "dashed",
    topic: Annotated[str | None, typer.Option(help="the bag's fix topic, where it has several")] = None,
    extend: Annotated[float, typer.Option(help="run the lane on this far [m] past the drive's ends (a tracker's "
                                          "look-ahead)")] = 30.0,
) -> None:
    """Draw a Lanelet2 lane along a recorded drive's fixes, smoothed (teach the path once, track it
    again): a map with one route, for sim, replay and maps info (maps/from_track.py)."""
    from hybridtrack.bags.track import from_track

    lane, (first, last) = from_track(log, out, width, smoothing, marking, topic, extend)
    hd = lane.hdmap
    radius = f"{1.0 / lane.max_curvature:.0f} m" if lane.max_curvature > 0 else "none"
    console.print(f"{out}: a {lane.width_m:g} m lane along {lane.last_fix_s - lane.first_fix_s:.1f} m of "
                  f"{escape(str(log))} ({lane.fixes} fixes over {lane.duration_s:.1f} s, {lane.kept} kept) and "
                  f"{lane.extend_m:g} m on past either end, {hd.length:.1f} m in all, UTM zone {hd.utm_zone}; route "
                  f"{first}:{last}, the map's one (--route may be left out)", highlight=False)
    console.print(f"smoothing (cutoff {lane.cutoff_m:g} m) moved the fixes by at most {100 * lane.moved_max_m:.1f} cm "
                  f"(at s = {lane.moved_max_at_m:.1f} m), RMS {100 * lane.moved_rms_m:.2f} cm; tightest radius "
                  f"{radius}; speed {3.6 * hd.speed_limit.min():.0f}-{3.6 * hd.speed_limit.max():.0f} km/h as driven",
                  highlight=False)
    for why, n in lane.skipped.items():
        console.print(f"[yellow]left out:[/yellow] {n} {escape(why)}", highlight=False)


import_app = typer.Typer(no_args_is_help=True, help="Drives recorded by others, as ROS 2 bags in standard types.")
app.add_typer(import_app, name="import")


@import_app.command("comma2k19")
def import_comma2k19(
    segment: Annotated[Path, typer.Argument(help="a comma2k19 segment folder (.../DONGLE|START_TIME/SEGMENT)")],
    out: Annotated[Path, typer.Option(help="the bag folder to write (replaced if it exists)")],
    poses: Annotated[str, typer.Option(help="laika (the fused decimetre poses, with orientation) | ublox (the "
                                       "receiver's fixes; the IMU a gyro alone)")] = "laika",
    style: Annotated[str, typer.Option(help="standard (ROS types, wheel speed a TwistStamped) | autoware "
                                       "(Autoware's topic names and VelocityReport)")] = "standard",
    vehicle: Annotated[str, typer.Option(help="the car, whose steering ratio turns the steering-wheel angle into "
                                         "the road-wheel angle: a shipped name or a vehicle file")
                       ] = "toyota-rav4-2017",
) -> None:
    """Write a comma2k19 segment (its processed logs) as a ROS 2 bag in standard types on a UTC
    clock, as another stack records a drive (bags/comma2k19.py)."""
    from rich.table import Table

    from hybridtrack.bags.comma2k19 import import_segment

    rep = import_segment(segment, out, poses, style, vehicle)
    table = Table(title=f"{out}: comma2k19 segment, poses {rep.poses}, style {rep.style}, vehicle {rep.vehicle}")
    for col in ("topic", "type", "messages"):
        table.add_column(col)
    for name, (kind, n) in rep.topics.items():
        table.add_row(name, kind, str(n))
    console.print(table)
    latency = f"; the u-blox fixes logged {1e3 * rep.ublox_latency_s:.0f} ms after they were measured (median)" \
        if rep.ublox_latency_s is not None else ""
    console.print(f"{rep.duration_s:.1f} s from {rep.utc_start} (UTC = boot clock + {rep.utc_offset_s:.6f} s); UTM "
                  f"zone {rep.utm_zone}, meridian convergence {rep.convergence_deg:+.3f} deg{latency}", highlight=False)
    for why, n in rep.skipped.items():
        console.print(f"[yellow]left out:[/yellow] {n} {escape(why)}", highlight=False)
    for note in rep.notes:
        console.print(escape(note), highlight=False)


roads_app = typer.Typer(no_args_is_help=True, help="Random roads in the scenario format: generate, profiles.")
app.add_typer(roads_app, name="roads")


@roads_app.command("generate")
def roads_generate(
    n: Annotated[int, typer.Option("--n", help="how many roads to write")],
    seed: Annotated[int, typer.Option(help="road seed of the first road; the next are SEED + 1, ... (a road "
                                           "that is not drivable is skipped and the next seed drawn)")],
    out: Annotated[Path, typer.Option(help="folder to write the scenario files into")],
    profile: Annotated[str, typer.Option(help="mixed | urban | rural")] = "mixed",
    strict: Annotated[bool, typer.Option(help="refuse (instead of skip) a road the reference cannot drive")] = False,
    workers: Annotated[int, typer.Option(help="processes for the drivability checks (default: both cores)")] = 2,
) -> None:
    """Write N random roads (scenario files) that the reference driver can drive."""
    from hybridtrack.roads import check_generate, generate_roads

    check_generate(n, seed, profile, out, workers)  # before the progress bar opens
    with Bar("roads") as bar:
        task = bar.add_task("", total=n)
        made = generate_roads(n, seed, out, profile, strict, workers=workers,
                              progress=lambda done, total, name: bar.update(task, completed=done, description=name))
    for name, why in made.skipped:
        console.print(f"[yellow]skipped {name}:[/yellow] not drivable, the reference failed ({why})")
    console.print(f"{len(made.written)} roads written to {out}/ (profile {profile}, road seeds from {seed}; "
                  f"{len(made.skipped)} skipped)")


@roads_app.command("profiles")
def roads_profiles() -> None:
    """The road profiles and what they draw."""
    from rich.table import Table

    from hybridtrack.roads import PROFILES

    table = Table(title="road profiles (docs/scenarios.md)")
    for col in ("profile", "length [m]", "radius [m]", "cap [km/h]", "a_lat [m/s2]", "elements", "per km"):
        table.add_column(col)
    for p in PROFILES.values():
        elements = ", ".join(f"{k} {v:.2f}" for k, v in p.elements.items())
        per_km = (f"tunnels {p.tunnels_per_km}, GNSS zones {p.gnss_zones_per_km}, junctions {p.junctions_per_km}, "
                  f"worn paint {p.worn_per_km}")
        table.add_row(p.name, f"{p.length[0]:.0f}-{p.length[1]:.0f}", f"{p.radius[0]:.0f}-{p.radius[1]:.0f}",
                      f"{p.speed_cap[0]:.0f}-{p.speed_cap[1]:.0f}", f"{p.a_lat[0]}-{p.a_lat[1]}", elements, per_km)
    console.print(table)


@app.command()
def campaign(
    folder: Annotated[Path | None, typer.Argument(help="folder of scenario files (or use --generate)")] = None,
    generate: Annotated[int | None, typer.Option(help="generate this many roads instead of reading a folder")] = None,
    seed: Annotated[int, typer.Option(help="road seed of the first generated road")] = 0,
    profile: Annotated[str, typer.Option(help="profile of the generated roads: mixed | urban | rural")] = "mixed",
    tracker: Annotated[list[str] | None, typer.Option(help="tracker (repeatable); default: all")] = None,
    seeds: Annotated[int, typer.Option(help="noise seeds 0 .. K-1 for every road")] = 1,
    workers: Annotated[int, typer.Option(help="processes (default: both cores)")] = 2,
    perception: Annotated[str, typer.Option(help="oracle | enet")] = "oracle",
    json_path: Annotated[Path | None, typer.Option("--json", help='write {"runs": [...], "summary": {...}} here')
                         ] = None,
    report: Annotated[Path | None, typer.Option(help="write the plots (and the generated roads, in roads/) into this "
                                                "folder; without it the roads go next to the --json file")] = None,
    record: Annotated[Path | None, typer.Option(
        help="write each drive as a ROS 2 bag (MCAP) into this folder (needs the bags extra)")] = None,
    executor: Annotated[str, typer.Option(help="local (a process pool) | ray (a Ray instance or cluster)")] = "local",
    address: Annotated[str | None, typer.Option(help="with --executor ray: the cluster's head (host:port, or "
                                                "auto); without it a local Ray instance is started")] = None,
    vehicle: VehicleOption = None,
) -> None:
    """Robustness campaign: every tracker on every road (a folder of scenario files, or generated
    roads), success with Wilson intervals, the best-single-tracker bound, the failure causes."""
    import tempfile
    from contextlib import nullcontext

    from hybridtrack.campaign.runner import CampaignError, check_counts, discover, run_campaign
    from hybridtrack.cli.tables import campaign_tables
    from hybridtrack.roads import check_generate, generate_roads, get_profile
    from hybridtrack.sim.perception import check_perception
    from hybridtrack.trackers.registry import BUILTINS

    if (folder is None) == (generate is None):
        raise CampaignError("give a folder of scenario files or --generate N, not both and not neither")
    check_counts(**({"generate": generate} if generate is not None else {}), seeds=seeds, workers=workers)
    check_count("--seed", seed, 0)
    get_profile(profile)
    check_perception(perception)
    check_executor(executor, address)
    car = _vehicle(vehicle)
    trackers_ = tracker or list(BUILTINS)
    tmp = None
    if generate is not None:  # the roads are kept where the results that name them are
        if report is not None:
            roads_dir = report / "roads"
        elif json_path is not None:
            roads_dir = json_path.parent / f"{json_path.stem}-roads"
        else:
            tmp = tempfile.TemporaryDirectory(prefix="hybridtrack-roads-")
            roads_dir = Path(tmp.name)
        check_generate(generate, seed, profile, roads_dir, workers, executor, address)
    else:
        files = discover(folder)
    # on Ray, one instance for the roads' checks and the drives: started (or joined) once, and the inner
    # make_executor calls find it running and leave it so
    shared = make_executor(executor, workers, address) if executor == "ray" and generate is not None else nullcontext()
    with shared, Bar("campaign") as bar:
        task = bar.add_task("", total=None)
        if generate is not None:
            made = generate_roads(generate, seed, roads_dir, profile, workers=workers, executor=executor,
                                  address=address, progress=lambda done, total, name: bar.update(
                                      task, completed=done, total=total, description=f"generating {name}"))
            files = made.written
            for name, why in made.skipped:
                console.print(f"[yellow]skipped {name}:[/yellow] not drivable, the reference failed ({why})")
        try:
            result = run_campaign(files, trackers_, list(range(seeds)), workers, perception,
                                  lambda done, total, what: bar.update(task, completed=done, total=total,
                                                                       description=what), record,
                                  executor, address, vehicle=car)
        finally:
            if tmp is not None:
                tmp.cleanup()
    trackers_ = result["summary"]["trackers"]
    for table in campaign_tables(result["summary"], trackers_):
        console.print(table)
    for b in result["summary"]["broken_files"]:
        console.print(f"[red]broken file {b['file']}:[/red] {b['error']}")
    for name in result["summary"]["not_drivable"]:
        console.print(f"[yellow]{name}:[/yellow] not drivable (the reference failed); its drives count in the "
                      "rates but not in the reference-completed ones")
    for r in result["runs"]:
        if r.get("error"):
            console.print(f"[red]error in {r['scenario']} / {r['tracker']} / seed {r['seed']}:[/red] {r['error']}")
    _write_json(json_path, result)
    if report is not None and result["runs"]:
        from hybridtrack.campaign.report import write_report

        paths = write_report(result, report, trackers_, perception=perception, vehicle=car)
        console.print(f"report: {len(paths)} plots in {report}/")


@app.command()
def faults(
    scenario: Annotated[list[str] | None, typer.Option(help="scenario (repeatable); default: shuttle")] = None,
    runs: Annotated[int, typer.Option(help="random fault schedules per scenario and intensity")] = 100,
    seed: Annotated[int, typer.Option(help="run i draws its schedule and noise from seed + i")] = 0,
    intensity: Annotated[list[str] | None, typer.Option(help="low | mid | high (repeatable); default: mid")] = None,
    kind: Annotated[list[str] | None, typer.Option(help="draw only these fault kinds (repeatable); default: all")
                    ] = None,
    tracker: Annotated[list[str] | None, typer.Option(help="tracker (repeatable); default: every built-in but "
                                                      "the reference")] = None,
    workers: Annotated[int, typer.Option(help="processes (default: both cores)")] = 2,
    perception: Annotated[str, typer.Option(help="oracle | enet")] = "oracle",
    executor: Annotated[str, typer.Option(help="local (a process pool) | ray (a Ray instance or cluster)")] = "local",
    address: Annotated[str | None, typer.Option(help="with --executor ray: the cluster's head (host:port, or "
                                                "auto); without it a local Ray instance is started")] = None,
    json_path: Annotated[Path | None, typer.Option("--json", help='write {"runs": [...], "summary": {...}} here')
                         ] = None,
    report: Annotated[Path | None, typer.Option(help="write the plots into this folder")] = None,
    vehicle: VehicleOption = None,
) -> None:
    """Fault campaign: random fault schedules (docs/faults.md) on each scenario, every tracker driving
    each; outcome rates (in lane, safe stop, left the lane) with Wilson intervals per tracker and
    fault kind, and the worst schedules with the command that replays each."""
    from hybridtrack.campaign.faults import run_faults
    from hybridtrack.cli.tables import faults_tables
    from hybridtrack.sim.perception import check_perception
    from hybridtrack.trackers.registry import BUILTINS

    check_count("--runs", runs)
    check_count("--seed", seed, 0)
    check_count("--workers", workers)
    check_perception(perception)
    check_executor(executor, address)
    car = _vehicle(vehicle)
    trackers_ = tracker or [t for t in BUILTINS if t != "reference"]
    with Bar("faults") as bar:
        task = bar.add_task("", total=None)
        result = run_faults(scenario or ["shuttle"], trackers_, runs, seed, intensity, kind, perception, workers,
                            executor, address, lambda done, total, what: bar.update(
                                task, completed=done, total=total, description=what), vehicle=car)
    summary = result["summary"]
    for table in faults_tables(summary):
        console.print(table)
    if summary["worst"]:
        console.print("[bold]worst schedules[/bold] (left the lane first; each line replays one):")
        for w in summary["worst"]:
            console.print(f"  {w['outcome']}: {escape(w['tracker'])} on {escape(w['scenario'])}, seed {w['seed']} "
                          f"({', '.join(w['kinds'])}): {escape(w['replay'])}", highlight=False)
    for r in result["runs"]:
        if r.get("error"):
            console.print(f"[red]error in {r['scenario']} / {r['tracker']} / seed {r['seed']}:[/red] {r['error']}")
    _write_json(json_path, result)
    if report is not None:
        from hybridtrack.campaign.report import write_fault_report

        paths = write_fault_report(result, report)
        console.print(f"report: {len(paths)} plots in {report}/")


lanes_app = typer.Typer(no_args_is_help=True,
                        help="Lanes: the pipeline (process, bench, frame) and ENet-SAD (render, train, eval).")
app.add_typer(lanes_app, name="lanes")


@lanes_app.command("process")
def lanes_process(
    image: Annotated[Path, typer.Argument(help="CULane-style label PNG (0 background, 1..4 lanes) at the camera's "
                                          "size (the Ioniq's: 1640 x 590), or with --enet a camera image")],
    json_path: Annotated[Path | None, typer.Option("--json", help="write path, lane_reliability, lanes here")] = None,
    plot: Annotated[Path | None, typer.Option(help="write the top-view / camera picture (paper Fig. 9) here")] = None,
    enet: Annotated[bool, typer.Option(help="IMAGE is a camera image: segment it with ENet-SAD first")] = False,
    model: Annotated[Path | None, typer.Option(help="ONNX model for --enet (default: the shipped one)")] = None,
    vehicle: VehicleOption = None,
) -> None:
    """Run the lane pipeline on one label image (or camera image, --enet) of the vehicle's camera:
    vision path, lane reliability, per-lane fits (the top view from that camera's intrinsics, mount
    and pitch)."""
    from rich.table import Table

    from hybridtrack.lanes.io import read_label_png
    from hybridtrack.lanes.pipeline import LANE_NAMES, LaneProcessor
    from hybridtrack.sensors.camera import CameraModel

    cam = CameraModel.from_vehicle(_vehicle(vehicle))
    if enet:
        from hybridtrack.perception.culane import read_image
        from hybridtrack.perception.segmenter import EnetSegmenter

        labels = EnetSegmenter(model).lane_labels(read_image(image), cam)
    else:
        labels = read_label_png(image, (cam.height, cam.width))
    proc = LaneProcessor(cam)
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
    with Bar("lanes bench") as bar:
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

    from hybridtrack.lanes.io import write_label_png
    from hybridtrack.maps.scenario import load_scenario
    from hybridtrack.sensors.camera import CameraModel
    from hybridtrack.sensors.oracle import OracleSegmenter
    from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

    sc = load_scenario(scenario)
    hd = sc.hdmap
    if not 0.0 <= station <= hd.length:
        raise HybridtrackError(f"--station must be within 0..{hd.length:.1f} m for {sc.name}")
    seg = OracleSegmenter(CameraModel.from_vehicle(IONIQ_ELECTRIC_2020), hd)
    x, y, yaw = hd.pose_at(station, lateral)
    frame = seg.render(0.0, x, y, yaw, station, lateral)
    write_label_png(out, frame.labels)
    console.print(f"{out}: {frame.lines_visible} lane lines in view")


@lanes_app.command("render")
def lanes_render(
    out: Annotated[Path, typer.Argument(help="CULane-format root to write")],
    frames: Annotated[int, typer.Option(help="frames to render")] = 200,
    seed: Annotated[int, typer.Option(help="seed of the roads, poses and looks")] = 1000,
    scenes: Annotated[str, typer.Option(help="random (training roads) | builtin (the nine scenarios)")] = "builtin",
    split: Annotated[str, typer.Option(help="list file name: list/SPLIT_gt.txt")] = "test",
    scale: Annotated[int, typer.Option(help="1 = CULane's 1640 x 590, 5 = the network's 328 x 118")] = 1,
) -> None:
    """Render synthetic RGB frames with their lanes and labels, in the CULane format."""
    from hybridtrack.perception.culane import CulaneWriter
    from hybridtrack.perception.dataset import render_frames, scaled_camera
    from hybridtrack.sensors.camera import IMAGE_HEIGHT, IMAGE_WIDTH

    if frames < 1 or scale < 1:
        raise HybridtrackError("--frames and --scale must be at least 1")
    cam = scaled_camera(IMAGE_WIDTH // scale, IMAGE_HEIGHT // scale)
    writer = CulaneWriter(out, split)
    with Bar("lanes render") as bar:
        task = bar.add_task("", total=frames)
        for k, (spec, f) in enumerate(render_frames(cam, frames, seed, scenes, lambda: bar.advance(task))):
            writer.add(f"{k:05d}_{spec.scene}", f.image, f.labels, f.lanes)
    console.print(f"{writer.close()}: {frames} frames of {cam.width} x {cam.height} px")


@lanes_app.command("train")
def lanes_train(
    out: Annotated[Path, typer.Option(help="folder for checkpoint.pt, config.json, enet_sad.onnx")] = Path("out/train"),
    steps: Annotated[int, typer.Option(help="optimiser steps")] = 3000,
    batch: Annotated[int, typer.Option(help="images per step")] = 6,
    frames: Annotated[int, typer.Option(help="training frames rendered from random roads")] = 3600,
    seed: Annotated[int, typer.Option(help="seed of the data, augmentation and initialisation")] = 0,
    sad_start: Annotated[int, typer.Option(help="step from which self attention distillation is on")] = 1800,
    resume: Annotated[bool, typer.Option(help="continue from OUT/checkpoint.pt")] = False,
    export: Annotated[Path | None, typer.Option(help="also write the ONNX model here")] = None,
    threads: Annotated[int, typer.Option(help="torch threads")] = 2,
) -> None:
    """Train ENet-SAD on synthetic frames (PyTorch, CPU), then export it to ONNX. The defaults
    give the shipped model (about 22 min on two idle cores)."""
    import shutil

    from hybridtrack.perception.train import TrainConfig, export_onnx, load_model, train

    cfg = TrainConfig(steps=steps, batch=batch, frames=frames, seed=seed, sad_start=sad_start, threads=threads)
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  TextColumn("{task.fields[loss]}"), console=err_console) as bar:
        render = bar.add_task("render", total=frames, loss="")
        task = bar.add_task("train", total=steps, loss="")

        def on_step(k: int, loss: float) -> None:
            bar.update(task, completed=k, loss=f"loss {loss:.4f}")

        result = train(cfg, out, resume=resume, on_step=on_step, on_frame=lambda: bar.advance(render))
    diff = export_onnx(load_model(out / "checkpoint.pt"), out / "enet_sad.onnx")
    if export is not None:
        export.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(out / "enet_sad.onnx", export)
    losses = result["losses"]
    head, tail = float(np.mean(losses[:50])), float(np.mean(losses[-50:]))
    console.print(f"{out / 'enet_sad.onnx'}: loss {head:.4f} (first 50 steps) -> {tail:.4f} (last 50); "
                  f"ONNX matches PyTorch within {diff:.1e}")


@lanes_app.command("eval")
def lanes_eval(
    model: Annotated[Path | None, typer.Option(help="ONNX model (default: the shipped one)")] = None,
    data: Annotated[Path | None, typer.Option(help="a CULane-format root instead of the synthetic test set")] = None,
    split: Annotated[str, typer.Option(help="list file of --data")] = "test",
    frames: Annotated[int, typer.Option(help="synthetic test frames (built-in scenarios, seed 1000)")] = 300,
    json_path: Annotated[Path | None, typer.Option("--json", help="write f1, precision, recall, infer_ms_median")
                         ] = None,
) -> None:
    """CULane F1 of a segmentation model on the held-out synthetic test set (or a CULane root)."""
    from hybridtrack.perception.evaluate import evaluate

    with Bar("lanes eval") as bar:
        task = bar.add_task("", total=None)
        out = evaluate(model, data, split, frames, lambda done, total: bar.update(task, completed=done, total=total))
    console.print(f"{out['frames']} frames ({out['data']}): F1 {out['f1']:.3f}, precision {out['precision']:.3f}, "
                  f"recall {out['recall']:.3f}; inference median {out['infer_ms_median']:.1f} ms (one thread)")
    _write_json(json_path, out)


def main() -> None:
    try:
        app()
    except HybridtrackError as exc:
        err_console.print(f"[red]error:[/red] {escape(str(exc))}", highlight=False)
        sys.exit(2)
    except OSError as exc:
        err_console.print(f"[red]error:[/red] {escape(str(exc))}", highlight=False)
        sys.exit(2)


if __name__ == "__main__":
    main()

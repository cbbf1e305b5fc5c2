"""Replay: the trackers and the observer open loop on a recorded drive (a ROS 2 bag), ours or
another stack's, and the GNSS reliability timeline of a plain NMEA log (docs/recording.md).

Time (SPEC section 13). A message's log time is when it became available; its header stamp is
when it was measured. Messages are taken in the order of their log times (sensors before the
vehicle bus of the same instant, as the simulator delivers them), and every measurement carries
its header stamp: a fix, an IMU sample, a camera frame, the driven steering. Every wheel-speed
message is a control instant at its header stamp, at which each tracker due at its own rate
computes its command from the latest fix, IMU sample and lane measurement, so a receiver's
latency (a fix measured 0.2 s before it was logged) is carried forward by the trackers as in the
simulator. A message whose stamp goes back behind its topic's previous one is counted ("out of
order") and not used: it is not newer than what is held. A bag that ``--record`` wrote from the
simulator replays to the same commands as that run's shadow mode, bit for bit (its times are
rebuilt as tick x dt; its NMEA fixes keep the receiver's measurement time).

What each input is and how a topic is found: ``bags/inputs.py``. A tracker whose inputs are
missing is listed as not run, with what it lacks, and the others run; a tracker that needs the
camera and also steers on GNSS (the observers) runs without one, with no lanes (Table 3's GPS
rows). Only when no tracker can run is it a ``BagError``.

Against the driven steering (a drive with a driver), each tracker's cycles with a command give
its RMSE(steer), its mean (command - driven) and, on the same cycles, two baselines: zero
steering, and the steering the map's curvature alone asks for, atan(L kappa) at the route point
nearest the rear axle (``curvature_steer``).
"""

from __future__ import annotations

import contextlib
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from hybridtrack.bags.inputs import (
    KEYS,
    RUN,
    BagError,
    Inputs,
    driven_steer,
    enu_yaw,
    find_inputs,
    gyro_only,
    imu_orientation,
    navsat_fix,
    stamp_ns,
    stamp_of,
    wheel_speed,
)
from hybridtrack.bags.messages import TOPICS, Topics, seconds
from hybridtrack.bags.png import decode_png
from hybridtrack.errors import HybridtrackError
from hybridtrack.geo import fix_to_utm, meridian_convergence, meridian_convergence_utm, true_to_grid_yaw
from hybridtrack.sensors.gnss import sim_time_of
from hybridtrack.sensors.imu import ImuSample
from hybridtrack.sensors.nmea import NmeaReader
from hybridtrack.trackers.base import Observation, SteeringCommand
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020, VehicleParams

__all__ = ["KEYS", "BagError", "ReplayResult", "TrackerTrace", "replay", "scenario_of"]

DECODE_AHEAD = 6  # camera frames decoded ahead of their use
DECODERS = 2  # threads decoding them (the decoding is as long as the rest of a replay)
CLOCK_GAP_NS = 10_000_000_000  # [ns] a first header stamp further than this from its log time: another clock
JUMP = 0.5  # [s] a gap between vehicle-bus messages longer than this is counted as a jump in time
SENSOR, BUS, DRIVEN = 0, 1, 2  # the order of messages with the same log time
BASELINE_FIX_AGE = 1.0  # [s] an older fix places the car nowhere for the curvature baseline
BASELINE_OFF_MAP = 10.0  # [m] a rear axle this far from the route is not on the map: no curvature baseline
NO_DRIVEN = ("the bag has no driven steering (hybridtrack_msgs/msg/SteeringCommand or Autoware's SteeringReport, "
             "--topic steering=NAME)")


@dataclass
class TrackerTrace:
    t: list = field(default_factory=list)  # [s] the control instants it ran
    steer: list = field(default_factory=list)  # [rad], nan where it gave no command
    source: list = field(default_factory=list)
    reason: list = field(default_factory=list)
    choice: list = field(default_factory=list)  # an observer's: (active, gps_reliable, complex_road, lane_reliable)


@dataclass
class ReplayResult:
    bag: str
    meta: dict
    scenario: str | None
    topics: list[str]
    ticks: int
    traces: dict[str, TrackerTrace]  # the trackers that ran
    driven: tuple[np.ndarray, np.ndarray]  # (t, steer) of the recorded steering, when the bag has it
    switches: dict[str, list]
    counts: dict[str, int]  # what was skipped or out of order, by kind (and topic, where one topic had it)
    errors: dict[str, str] = field(default_factory=dict)  # a tracker that raised: its error
    not_run: dict[str, str] = field(default_factory=dict)  # a tracker not run: what it lacks
    notes: dict[str, str] = field(default_factory=dict)  # a tracker run without an input it can do without
    inputs: dict[str, str] = field(default_factory=dict)  # key -> the topic read, and how it was found
    tick_t: np.ndarray = field(default_factory=lambda: np.zeros(0))  # [s] the control instants
    curvature_steer: np.ndarray = field(default_factory=lambda: np.zeros(0))  # [rad] the map's, per instant (nan)
    curvature_missing: str | None = None  # why there is no curvature baseline at all
    time_origin_ns: int = 0  # [ns] the ROS time of replay's t = 0 (0 for a simulator bag: its own clock)
    vehicle: str = ""  # the vehicle's name (--vehicle, or the bag's)
    vehicle_note: str | None = None  # where --vehicle is not the car the bag was recorded with

    def _cycles(self, name: str):
        """A tracker's cycles with a command and a driven steering before them: (commands,
        driven, index of the control instant) or None."""
        t_d, s_d = self.driven
        tr = self.traces.get(name)
        if tr is None or not len(t_d) or not tr.t:
            return None
        t = np.asarray(tr.t)
        k = np.searchsorted(t_d, t + 1e-9, side="right") - 1
        steer = np.asarray(tr.steer, dtype=float)
        ok = (k >= 0) & np.isfinite(steer)
        if not ok.any():
            return None
        tick = np.minimum(np.searchsorted(self.tick_t, t[ok] - 1e-9), max(len(self.tick_t) - 1, 0))
        return steer[ok], s_d[k[ok]], tick

    def rmse_steer_deg(self, name: str) -> float | None:
        """RMSE(steer) [deg] of a tracker's commands against the driven steering at the same instants."""
        cycles = self._cycles(name)
        if cycles is None:
            return None
        steer, driven, _ = cycles
        return float(np.degrees(np.sqrt(np.mean((steer - driven) ** 2))))

    def comparison(self, name: str) -> dict | None:
        """Against the driven steering, on the tracker's cycles with a command: their number, its
        RMSE(steer) and mean (command - driven) [deg], and the same for zero steering and for the
        map's curvature steering on those cycles (the curvature's on those where the car is on
        the map, counted)."""
        cycles = self._cycles(name)
        if cycles is None:
            return None
        steer, driven, tick = cycles
        curv = self.curvature_steer[tick] if len(self.curvature_steer) else np.full(len(steer), math.nan)
        on_map = np.isfinite(curv)
        return {"cycles": int(len(steer)), **_errors(steer, driven),
                "baselines": {"zero": _errors(np.zeros(len(steer)), driven),
                              "curvature": {"cycles": int(on_map.sum()), **_errors(curv[on_map], driven[on_map])}}}

    @property
    def driven_missing(self) -> str | None:
        """Why there is nothing to compare with (no driven steering in the bag), None where there is."""
        return None if len(self.driven[0]) else NO_DRIVEN

    def empty_because(self, name: str) -> str | None:
        """Why a tracker's comparison with the driven steering is empty (None: it is not)."""
        if name in self.not_run:
            return f"not run: {self.not_run[name]}"
        if not len(self.driven[0]):
            return NO_DRIVEN
        if self._cycles(name) is None:
            return "no command on a cycle with a driven steering"
        return None

    def as_dict(self) -> dict:
        out = {"bag": self.bag, "scenario": self.scenario, "vehicle": self.vehicle, "vehicle_note": self.vehicle_note,
               "ticks": self.ticks,
               "topics_found": self.topics,
               "inputs": self.inputs, "counts": self.counts, "errors": self.errors, "not_run": self.not_run,
               "notes": self.notes, "driven_steering": bool(len(self.driven[0])),
               "curvature_baseline_missing": self.curvature_missing, "time_origin_ns": self.time_origin_ns,
               "trackers": {}}
        for name, tr in self.traces.items():
            steer = np.asarray(tr.steer, dtype=float)
            cmp = self.comparison(name) or {}
            out["trackers"][name] = {
                "commands": int(np.isfinite(steer).sum()), "no_command": int((~np.isfinite(steer)).sum()),
                "command_share": float(np.isfinite(steer).mean()) if len(steer) else None,
                "rmse_steer_vs_driven_deg": cmp.get("rmse_steer_vs_driven_deg"),
                "mean_command_minus_driven_deg": cmp.get("mean_command_minus_driven_deg"),
                "compared_cycles": cmp.get("cycles", 0), "baselines": cmp.get("baselines"),
                "empty_because": self.empty_because(name),
                "t": [round(v, 4) for v in tr.t],
                "steer_deg": [None if not math.isfinite(v) else round(math.degrees(v), 5) for v in tr.steer],
                "source": tr.source, "switches": self.switches.get(name, [])}
            if tr.choice:
                out["trackers"][name]["observer"] = [
                    {"active": a, "gps_reliable": g, "complex_road": c, "lane_reliable": lane}
                    for a, g, c, lane in tr.choice]
        return out

    def write_bag(self, path: str | Path) -> None:
        """The replay's commands (/replay/commands) and observer decisions (/replay/observer) as a bag."""
        from hybridtrack.bags.messages import CHOICE, COMMAND, choice, command, typestore
        from hybridtrack.bags.recorder import BagSink

        sink = BagSink(path)
        sink.open(typestore())
        sink.add("/replay/commands", COMMAND)
        sink.add("/replay/observer", CHOICE)
        try:
            for name, tr in self.traces.items():
                for k, t in enumerate(tr.t):
                    ok = math.isfinite(tr.steer[k])
                    sink.write("/replay/commands", round(t * 1e9), command(
                        t, "base_link", name, tr.source[k] or "", ok, tr.steer[k] if ok else 0.0, tr.reason[k] or ""))
                for t, (active, gps, complex_road, lane) in zip(tr.t, tr.choice, strict=False):
                    sink.write("/replay/observer", round(t * 1e9), choice(t, "base_link", active, gps, complex_road,
                                                                            lane))
        finally:
            sink.close()


def _errors(steer: np.ndarray, driven: np.ndarray) -> dict:
    """RMSE and mean of (steer - driven) [deg] (None over no cycle)."""
    if not len(steer):
        return {"rmse_steer_vs_driven_deg": None, "mean_command_minus_driven_deg": None}
    d = steer - driven
    return {"rmse_steer_vs_driven_deg": float(np.degrees(np.sqrt(np.mean(d**2)))),
            "mean_command_minus_driven_deg": float(np.degrees(np.mean(d)))}


def _reader(path: Path):
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as exc:
        raise HybridtrackError("ROS 2 bags need the rosbags package: pip install 'hybridtrack[bags]'") from exc
    return AnyReader([path])


def _open(path: Path, topics: Topics):
    """The bag opened (its reader, to be closed), its topics with their types, and its run record
    (empty for a bag of another stack)."""
    import json

    if not path.exists():
        raise BagError(f"bag {path}: no such file or folder")
    reader = None
    try:
        reader = _reader(path)
        reader.open()
        types = {c.topic: c.msgtype for c in reader.connections}
        meta = {}
        runs = [c for c in reader.connections if c.topic == topics.run and c.msgtype == RUN]
        for conn, _, raw in reader.messages(connections=runs) if runs else ():  # (no list: every topic)
            meta = json.loads(reader.deserialize(raw, conn.msgtype).data)
            break
    except Exception as exc:  # noqa: BLE001 - rosbags' errors for a truncated or foreign file vary
        if reader is not None:
            with contextlib.suppress(Exception):  # (not open, when opening failed)
                reader.close()
        if isinstance(exc, HybridtrackError):
            raise
        raise BagError(f"bag {path}: cannot be read ({type(exc).__name__}: {exc})") from exc
    if not types:
        reader.close()
        raise BagError(f"bag {path}: it has no topics")
    if "vehicle" not in meta:  # another writer's bag (the comma2k19 import) names it in rosbag2's custom_data
        car = _custom_data(path).get("hybridtrack.vehicle")
        if car:
            meta["vehicle"] = car
    return reader, types, meta


def _custom_data(path: Path) -> dict:
    """rosbag2's ``custom_data`` of a bag folder's metadata.yaml ({} where there is none)."""
    import yaml

    info = path / "metadata.yaml" if path.is_dir() else None
    if info is None or not info.is_file():
        return {}
    try:
        data = yaml.safe_load(info.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise BagError(f"bag {path}: {info.name} cannot be read ({exc})") from exc
    custom = (data.get("rosbag2_bagfile_information") or {}).get("custom_data") or {}
    return custom if isinstance(custom, dict) else {}


def vehicle_of(meta: dict, given: VehicleParams | None) -> tuple[VehicleParams, str | None]:
    """The vehicle to replay: ``given`` (--vehicle), else the one the bag was recorded with, else the
    Ioniq; and a note where the given one is not the bag's."""
    from hybridtrack.vehicle.files import load_vehicle, shipped_vehicles

    recorded = meta.get("vehicle")
    if given is not None:
        note = (f"replayed with --vehicle {given.name}; the bag was recorded with {recorded}"
                if recorded and recorded != given.name else None)
        return given, note
    if not recorded:
        return IONIQ_ELECTRIC_2020, None
    if recorded not in shipped_vehicles():
        raise BagError(f"the bag was recorded with vehicle {recorded!r}, which is not shipped "
                       f"(hybridtrack vehicles): give its file with --vehicle FILE.yaml")
    return load_vehicle(recorded), None


def _read(path: Path, reader, inputs: Inputs, keys: list[str]) -> list:
    """(log time [ns], rank, sequence, key, message type, message) of the keys' topics, in log order."""
    events = []
    key_of = {inputs.topics[k]: k for k in keys if k in inputs.topics}
    try:
        conns = [c for c in reader.connections if c.topic in key_of]
        rank = {"wheel": BUS, "steering": DRIVEN}
        for seq, (conn, ts, raw) in enumerate(reader.messages(connections=conns)):
            key = key_of[conn.topic]
            events.append((ts, rank.get(key, SENSOR), seq, key, conn.msgtype, reader.deserialize(raw, conn.msgtype)))
    except Exception as exc:  # noqa: BLE001
        raise BagError(f"bag {path}: cannot be read ({type(exc).__name__}: {exc})") from exc
    events.sort(key=lambda e: (e[0], e[1], e[2]))
    return events


def scenario_of(meta: dict):
    """The scenario a simulator bag was recorded on (its name, file or map route)."""
    from hybridtrack.maps.scenario import lanelet_scenario, load_scenario

    ref = meta.get("scenario_ref") or {}
    if "builtin" in ref:
        return load_scenario(ref["builtin"])
    if "route" in ref:
        origin = tuple(ref["origin"]) if ref.get("origin") else None
        return lanelet_scenario(ref["file"], *ref["route"], origin)
    if "file" in ref:
        return load_scenario(ref["file"])
    return None


def replay(bag: str | Path, trackers: list[str] | None = None, scenario=None, perception: str = "oracle",
           topics: Topics = TOPICS, vehicle: VehicleParams | None = None,
           choose: dict[str, str] | None = None) -> ReplayResult:
    """Run ``trackers`` (default: the recorded run's driver and shadows) open loop on the bag.

    ``vehicle``: the car (None: the one the bag names, our recorder's run record or the comma2k19
    import's ``custom_data``, else the Ioniq; ``vehicle_of``).

    ``scenario``: the map the GPS trackers follow (a Scenario, a name or a file); default: the one
    the bag says it was recorded on. ``topics``: the names tried first for each input (ours by
    default); ``choose``: key -> topic, the ``--topic`` choices among several topics of a type
    (bags/inputs.py). Under one BLAS thread, as bench and campaign drive
    (scale.executor.run_task): the trackers' matrices are tiny.
    """
    with threadpool_limits(limits=1):
        return _replay(bag, trackers, scenario, perception, topics, vehicle, dict(choose or {}))


def _replay(bag: str | Path, trackers: list[str] | None, scenario, perception: str, topics: Topics,
            vehicle: VehicleParams | None, choose: dict[str, str]) -> ReplayResult:
    from hybridtrack.maps.scenario import Scenario, load_scenario
    from hybridtrack.trackers.registry import make_tracker, resolve

    path = Path(bag)
    reader, types, meta = _open(path, topics)
    try:  # (one reader: opening a bag parses its type definitions)
        vehicle, vehicle_note = vehicle_of(meta, vehicle)
        if scenario is None:
            scenario = scenario_of(meta)
        elif not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario)
        names = trackers or [n for n in [meta.get("tracker"), *meta.get("shadows", [])] if n and n != "reference"]
        if not names:
            raise BagError(f"bag {path}: name the trackers to replay (--tracker)")
        if "reference" in names:
            raise BagError("the reference driver reads the true state, which a recorded drive does not have")
        for n in names:
            resolve(n)
        hdmap = scenario.hdmap if scenario is not None else None
        built = {n: make_tracker(n, vehicle, hdmap) for n in names}
        simulated = meta.get("recorder") == "hybridtrack sim"
        needs = set().union(*(t.needs for t in built.values()))
        # the GNSS fix is read for the curvature baseline too, where no tracker needs it
        inputs = find_inputs(path, types, topics, choose, perception, ours=simulated,
                             roles={"wheel", "steering", "gnss", *needs}, optional=frozenset({"gnss"} - needs))
        if "wheel" not in inputs.topics:
            raise BagError(f"bag {path} lacks {inputs.describe('wheel', topics)}: no control instants; "
                           f"its topics: {', '.join(sorted(types))}")
        keys = ["wheel", "steering", *([inputs.gnss] if inputs.gnss else []),
                *(["imu", "imu_rpy"] if "imu" in needs else []), *([inputs.camera] if "camera" in needs else [])]
        events = _read(path, reader, inputs, keys)
    finally:
        reader.close()
    has_rpy = "imu_rpy" in inputs.topics and "imu" in keys
    imu_problem = None
    if "imu" in inputs.topics and "imu" in keys and not has_rpy:
        imu_problem = imu_orientation(path, inputs.topics["imu"], [e[5] for e in events if e[3] == "imu"])
    run, not_run, notes = _who_runs(built, inputs, imu_problem, topics)
    if not run:
        raise BagError(_nothing_runs(path, built, inputs, imu_problem, topics, types))
    drive = _Drive(run, inputs, scenario, vehicle, perception, meta, has_rpy, events)
    drive.run(events)
    run_needs = set().union(*(t.needs for t in run.values()))
    used = {inputs.topics[k] for k in keys if k in inputs.topics and k not in ("steering", "imu_rpy")
            and (k == "wheel" or _role(k) in run_needs)}
    for topic in sorted(used - {inputs.topics[e[3]] for e in events}):
        drive.counts[f"no messages on {topic}"] = 1
    if drive.ticks == 0:
        raise BagError(f"bag {path}: no {inputs.topics['wheel']} messages with a stamp, so no control instants")
    drive.counts["nmea rejected"] = drive.reader.rejected
    return ReplayResult(
        bag=str(path), meta=meta, scenario=scenario.name if scenario is not None else None, topics=sorted(types),
        ticks=drive.ticks, traces=drive.traces, driven=(np.asarray(drive.driven_t), np.asarray(drive.driven_s)),
        switches={n: [sw for sw in getattr(t, "switches", []) if sw["from"] is not None]
                  for n, t in run.items() if hasattr(t, "switches")},
        counts=drive.counts, errors=drive.errors, not_run=not_run, notes=notes, vehicle=vehicle.name,
        vehicle_note=vehicle_note,
        inputs={k: f"{inputs.topics[k]} ({inputs.found_by[k]})" for k in keys if k in inputs.topics},
        tick_t=np.asarray(drive.tick_t), curvature_steer=np.asarray(drive.curvature),
        curvature_missing=None if hdmap is not None else "no map (--scenario or --map)",
        time_origin_ns=drive.origin_ns)


def _role(key: str) -> str:
    return {"nmea": "gnss", "fix": "gnss", "imu": "imu", "imu_rpy": "imu", "labels": "camera", "image": "camera"}.get(
        key, key)


def _lacks(trk, inputs: Inputs, imu_problem: str | None) -> list[str]:
    """The roles a tracker needs that the bag cannot give (a gyro-only IMU gives no yaw)."""
    out = []
    for need in sorted(trk.needs):
        if need == "gnss" and inputs.gnss is None:
            out.append("gnss")
        elif need == "imu" and ("imu" not in inputs.topics or imu_problem):
            out.append("imu")
        elif need == "camera" and inputs.camera not in inputs.topics and "gnss" not in trk.needs:
            out.append("camera")
        elif need not in ("gnss", "imu", "camera"):
            out.append(need)
    return out


def _what(role: str, inputs: Inputs, imu_problem: str | None, topics: Topics) -> str:
    if role == "imu" and "imu" in inputs.topics and imu_problem:
        return f"an IMU yaw ({imu_problem})"
    if role == "truth":
        return "the true state (a recorded drive does not have it)"
    if role in ("gnss", "imu", "camera"):
        return inputs.describe(role, topics)
    return f"{role!r} (replay reads no such input)"


def _who_runs(built: dict, inputs: Inputs, imu_problem: str | None, topics: Topics) -> tuple[dict, dict, dict]:
    """The trackers that run, those that do not (with what they lack) and notes on the ones that
    run without a camera (the observers, with no lanes)."""
    run, not_run, notes = {}, {}, {}
    for name, trk in built.items():
        lacking = _lacks(trk, inputs, imu_problem)
        if lacking:
            not_run[name] = "lacks " + "; ".join(_what(r, inputs, imu_problem, topics) for r in lacking)
        else:
            run[name] = trk
            if "camera" in trk.needs and inputs.camera not in inputs.topics:
                notes[name] = "no camera: runs with no lanes (Table 3's GPS rows)"
    return run, not_run, notes


def _nothing_runs(path: Path, built: dict, inputs: Inputs, imu_problem: str | None, topics: Topics,
                  types: dict) -> str:
    """The error of a bag on which no tracker can run: each missing input and who needs it."""
    by_role: dict[str, list[str]] = {}
    for name, trk in built.items():
        for role in _lacks(trk, inputs, imu_problem):
            by_role.setdefault(role, []).append(name)
    what = ", ".join(f"{_what(r, inputs, imu_problem, topics)} (needed by {', '.join(n)})" for r, n in by_role.items())
    return f"bag {path} lacks {what}; its topics: {', '.join(sorted(types))}"


class _Drive:
    """The replay's loop: the latest measurement of each input, and at each control instant the
    trackers due, the curvature baseline, the driven steering held."""

    def __init__(self, run: dict, inputs: Inputs, scenario, vehicle: VehicleParams, perception: str, meta: dict,
                 has_rpy: bool, events: list):
        from hybridtrack.sim.perception import make_frame_pipeline

        self.run_trackers, self.inputs, self.vehicle, self.perception = run, inputs, vehicle, perception
        self.simulated = meta.get("recorder") == "hybridtrack sim"
        self.dt = float(meta.get("dt", 0.0)) if self.simulated else 0.0
        self.origin_ns = 0 if self.simulated or not events else events[0][0] // 1_000_000_000 * 1_000_000_000
        self.hdmap = scenario.hdmap if scenario is not None else None
        self.zone = scenario.utm_zone if scenario is not None else int(meta.get("utm_zone", 52))
        wants_camera = any("camera" in t.needs for t in run.values())
        self.camera = inputs.camera if wants_camera and inputs.camera in inputs.topics else None
        self.pipeline = make_frame_pipeline(vehicle, perception) if self.camera is not None else None
        self.has_rpy = has_rpy
        self.enu = "imu" in {e[3] for e in events} and not has_rpy  # ENU orientations, turned to the grid
        self.gamma = None  # [rad] the meridian convergence they are turned with
        if self.hdmap is not None and self.enu:
            self.gamma = meridian_convergence_utm(float(self.hdmap.route.x[0]), float(self.hdmap.route.y[0]),
                                                  self.zone)
        for trk in run.values():
            trk.reset(0.0)
        self.reader = NmeaReader()
        self.latest_fix = self.latest_imu = self.latest_lanes = None
        self.yaw_rates: dict[int, float] = {}
        self.traces = {n: TrackerTrace() for n in run}
        self.next_due = dict.fromkeys(run, -math.inf)
        self.driven_t, self.driven_s, self.driven = [], [], 0.0
        self.tick_t, self.curvature = [], []
        self.s_hint: float | None = None
        self.counts = {"camera images undecodable": 0, "nmea rejected": 0, "time jumps": 0}  # + per topic, as met
        self.last_stamp: dict[str, int] = {}
        self.last_bus = None
        self.errors: dict[str, str] = {}
        self.ticks = 0
        self.events = events
        self.handlers = {"fix": self.on_fix, "nmea": self.on_nmea, "imu": self.on_imu, "imu_rpy": self.on_rpy,
                         "labels": self.on_camera, "image": self.on_camera, "steering": self.on_steering,
                         "wheel": self.on_wheel}

    def time(self, stamp) -> float:
        """[s] a builtin_interfaces/Time as replay's time: the simulator's tick x dt, rebuilt exactly from
        the nanoseconds; another stack's from ``origin_ns`` (a whole second at its start: the times stay
        exact to the nanosecond, where seconds since 1970 in a float would be 0.2 us apart)."""
        if self.dt > 0.0:
            return round(seconds(stamp) / self.dt) * self.dt
        return (stamp.sec * 1_000_000_000 + stamp.nanosec - self.origin_ns) * 1e-9

    def count(self, kind: str) -> None:
        self.counts[kind] = self.counts.get(kind, 0) + 1

    def run(self, events: list) -> None:
        import cv2

        # our recorder's label images decode in 0.1 ms (png.py); any other image is decoded one thread ahead
        # of its use (cv2 releases the GIL, and needs 1-2 ms a frame), a few at a time
        self.images = [k for k, e in enumerate(events) if e[3] == self.camera]
        self.pool, self.decoded, self.ahead = ThreadPoolExecutor(DECODERS), {}, 0
        self.cv2 = cv2
        self.ours = (self.perception != "enet" and bool(self.images)
                     and decode_png(bytes(events[self.images[0]][5].data)) is not None)
        try:
            for k, (log_ns, _, _, key, kind, msg) in enumerate(events):
                ns = stamp_ns(msg)
                if ns is None:
                    continue
                if key not in self.last_stamp and abs(ns - log_ns) > CLOCK_GAP_NS:
                    raise BagError(f"{self.inputs.topics[key]}'s header stamps are on another clock than "
                                   f"its log times ({(ns - log_ns) * 1e-9:+.1f} s at its first message; a stamp left "
                                   f"at 0, or a device's boot clock): they cannot be measurement times")
                if ns < self.last_stamp.get(key, -1):
                    self.count(f"out of order on {self.inputs.topics[key]}")  # not newer than what is held: not used
                    continue
                self.last_stamp[key] = ns
                self.handlers[key](k, kind, msg, ns)
        finally:
            self.pool.shutdown()

    # --- the inputs ---
    def on_fix(self, k: int, kind: str, msg, ns: int) -> None:
        st = msg.header.stamp
        fix, problem = navsat_fix(msg, self.time(st), self.zone, time_of_day=st.sec % 86400 + st.nanosec * 1e-9)
        if problem:
            self.count(problem)
        self._fix(fix)

    def on_nmea(self, k: int, kind: str, msg, ns: int) -> None:
        reader = self.reader
        before = reader.rejected
        fix = reader.feed(msg.sentence)
        if reader.rejected > before:
            self.latest_fix = None  # as the simulator's driver: no trusted fix until a good one arrives
        if fix is not None:
            utm = fix_to_utm(fix, self.zone) if fix.has_position else None
            stamp = sim_time_of(fix) if self.simulated else self.time(msg.header.stamp)
            self._fix(replace(fix, stamp=stamp, utm=utm))
        self.latest_fix = reader.with_rmc(self.latest_fix)  # its epoch's RMC (the Doppler course), as the simulator

    def _fix(self, fix) -> None:
        self.latest_fix = fix
        if self.enu and fix.has_position:
            self.gamma = meridian_convergence(fix.lat, fix.lon, self.zone)

    def on_imu(self, k: int, kind: str, msg, ns: int) -> None:
        rate = float(msg.angular_velocity.z)
        if self.has_rpy:  # our simulator's: the grid yaw comes on /imu/rpy with the same stamp
            self.yaw_rates[ns] = rate
            return
        if gyro_only(msg):
            self.count("imu samples without orientation")
            return
        yaw = enu_yaw(msg.orientation)
        if yaw is None:
            self.count("imu orientations not a unit quaternion")
            return
        if not math.isfinite(rate):
            self.count(f"non-finite values on {self.inputs.topics['imu']}")
            return
        if self.gamma is None:
            self.count("imu samples before a position (no meridian convergence)")
            return
        self.latest_imu = ImuSample(stamp=self.time(msg.header.stamp),
                                    yaw=true_to_grid_yaw(yaw, self.gamma), yaw_rate=rate)

    def on_rpy(self, k: int, kind: str, msg, ns: int) -> None:
        rate = self.yaw_rates.pop(ns, None)
        if rate is not None:
            self.latest_imu = ImuSample(stamp=self.time(msg.header.stamp), yaw=msg.vector.z, yaw_rate=rate)

    def on_camera(self, k: int, kind: str, msg, ns: int) -> None:
        from hybridtrack.sensors.camera import LaneFrame

        if self.ours:
            pixels = self._decode(k)
        else:
            while self.ahead < len(self.images) and len(self.decoded) < DECODE_AHEAD:
                self.decoded[self.images[self.ahead]] = self.pool.submit(self._decode, self.images[self.ahead])
                self.ahead += 1
            pixels = self.decoded.pop(k).result()
        if pixels is None:
            self.counts["camera images undecodable"] += 1
            return
        stamp = self.time(msg.header.stamp)
        frame = (LaneFrame(stamp=stamp, labels=None, lines_visible=0, image=pixels) if self.perception == "enet"
                 else LaneFrame(stamp=stamp, labels=pixels, lines_visible=0))
        self.latest_lanes = self.pipeline(frame)

    def _decode(self, k: int):
        cv2, enet = self.cv2, self.perception == "enet"
        data = bytes(self.events[k][5].data)
        if not enet and (img := decode_png(data)) is not None:
            return img
        try:
            img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR if enet else cv2.IMREAD_UNCHANGED)
        except cv2.error:
            return None
        shape_ok = img is not None and (img.ndim == 3 if enet else img.ndim == 2)
        return img if shape_ok else None  # a wrong kind of image is an undecodable one

    def on_steering(self, k: int, kind: str, msg, ns: int) -> None:
        steer = driven_steer(msg, kind)
        if not math.isfinite(steer):
            self.count(f"non-finite values on {self.inputs.topics['steering']}")
            return
        self.driven = steer
        self.driven_t.append(self.time(stamp_of(msg)))
        self.driven_s.append(steer)

    # --- a control instant ---
    def on_wheel(self, k: int, kind: str, msg, ns: int) -> None:
        t = self.time(msg.header.stamp)
        speed = wheel_speed(msg, kind)
        self.ticks += 1
        if not math.isfinite(speed):  # the trackers refuse it: no command this cycle
            self.count(f"non-finite values on {self.inputs.topics['wheel']}")
        if self.last_bus is not None and t - self.last_bus > JUMP:
            self.counts["time jumps"] += 1
        self.last_bus = t
        self.tick_t.append(t)
        self.curvature.append(self.curvature_steer(t, speed))
        obs = Observation(t=t, speed=speed, gnss=self.latest_fix, imu=self.latest_imu, lanes=self.latest_lanes,
                          truth=None, last_steer=self.driven)
        for name, trk in self.run_trackers.items():
            if t + 1e-9 < self.next_due[name]:
                continue
            self._command(name, trk, obs, t)

    def _command(self, name: str, trk, obs: Observation, t: float) -> None:
        from hybridtrack.sim.simulator import safe_command

        due = self.next_due[name]
        self.next_due[name] = (t if due == -math.inf else due) + 1.0 / trk.rate_hz
        try:
            cmd = safe_command(trk, obs)
        except Exception as exc:  # noqa: BLE001 - a tracker's bug: its trace stops, the others go on
            self.errors.setdefault(name, f"{type(exc).__name__}: {exc}")
            cmd = SteeringCommand(None, source=name, reason="crashed")
        tr = self.traces[name]
        tr.t.append(t)
        tr.steer.append(cmd.steer if cmd.ok else math.nan)
        tr.source.append(cmd.source)
        tr.reason.append(cmd.reason)
        signals = getattr(trk, "signals", None)
        if signals is not None:  # the observer's choice and its three signals, each cycle
            tr.choice.append((getattr(trk, "active", None) or "", *signals))

    def curvature_steer(self, t: float, speed: float) -> float:
        """[rad] the steering the map's curvature alone asks for now: atan(L kappa) at the route
        point nearest the rear axle. The rear axle is the latest fix less the antenna's lever arm
        (``vehicle.gnss_x`` along the IMU's yaw, the route's where there is no IMU sample), moved on
        along the route by the wheel speed over the fix's age; nan without a map, without a fresh
        fix with a position, or off the map."""
        fix, hdmap = self.latest_fix, self.hdmap
        if hdmap is None or fix is None or not fix.has_position or fix.stamp is None:
            return math.nan
        age = t - fix.stamp
        if not (age <= BASELINE_FIX_AGE and math.isfinite(speed)):
            return math.nan
        ax, ay = fix_to_utm(fix, self.zone)
        at = hdmap.project(ax, ay, self.s_hint)
        yaw = self.latest_imu.yaw if self.latest_imu is not None else at.yaw
        lever = self.vehicle.gnss_x
        rear = hdmap.project(ax - lever * math.cos(yaw), ay - lever * math.sin(yaw), at.s)
        self.s_hint = rear.s
        if abs(rear.lateral) > BASELINE_OFF_MAP:
            return math.nan
        s = rear.s + max(speed, 0.0) * max(age, 0.0)
        return math.atan(self.vehicle.wheelbase * float(hdmap.route.kappa[hdmap.index(s)]))



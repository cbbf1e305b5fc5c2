"""Replay: the trackers and the observer open loop on a recorded drive (a ROS 2 bag), and the
GNSS reliability timeline of a plain NMEA log (docs/recording.md).

A bag's messages are read in the order of their log times (sensors before the vehicle bus of the
same instant, as the simulator delivers them); every wheel-speed message is a control instant at
which each tracker due at its own rate computes its command from the latest fix, IMU sample and
lane measurement. A bag that ``--record`` wrote from the simulator replays to the same commands
as that run's shadow mode, bit for bit.
"""

from __future__ import annotations

import contextlib
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from hybridtrack.bags.messages import TOPICS, Topics, seconds
from hybridtrack.bags.png import decode_png
from hybridtrack.errors import HybridtrackError
from hybridtrack.geo import fix_to_utm
from hybridtrack.sensors.gnss import sim_time_of
from hybridtrack.sensors.imu import ImuSample
from hybridtrack.sensors.nmea import NmeaReader
from hybridtrack.trackers.base import Observation, SteeringCommand
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020, VehicleParams

DECODE_AHEAD = 6  # camera frames decoded ahead of their use
DECODERS = 2  # threads decoding them (the decoding is as long as the rest of a replay)
JUMP = 0.5  # [s] a gap between vehicle-bus messages longer than this is counted as a jump in time
SENSOR, BUS, DRIVEN = 0, 1, 2  # the order of messages with the same log time


class BagError(HybridtrackError):
    """A bag that cannot be read, or lacks what a tracker needs (names the topics it has)."""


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
    traces: dict[str, TrackerTrace]
    driven: tuple[np.ndarray, np.ndarray]  # (t, steer) of the recorded steering, when the bag has it
    switches: dict[str, list]
    counts: dict[str, int]  # what was skipped or out of order, by kind
    errors: dict[str, str] = field(default_factory=dict)  # a tracker that raised: its error

    def rmse_steer_deg(self, name: str) -> float | None:
        """RMSE(steer) [deg] of a tracker's commands against the driven steering at the same instants."""
        t_d, s_d = self.driven
        tr = self.traces[name]
        if not len(t_d) or not tr.t:
            return None
        k = np.searchsorted(t_d, np.asarray(tr.t) + 1e-9, side="right") - 1
        steer = np.asarray(tr.steer)
        ok = (k >= 0) & np.isfinite(steer)
        if not ok.any():
            return None
        return float(np.degrees(np.sqrt(np.mean((steer[ok] - s_d[k[ok]]) ** 2))))

    def as_dict(self) -> dict:
        out = {"bag": self.bag, "scenario": self.scenario, "ticks": self.ticks, "topics_found": self.topics,
               "counts": self.counts, "errors": self.errors, "trackers": {}}
        for name, tr in self.traces.items():
            steer = np.asarray(tr.steer, dtype=float)
            out["trackers"][name] = {
                "commands": int(np.isfinite(steer).sum()), "no_command": int((~np.isfinite(steer)).sum()),
                "rmse_steer_vs_driven_deg": self.rmse_steer_deg(name),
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


EXPECTED = {"nmea": "nmea_msgs/msg/Sentence", "fix": "sensor_msgs/msg/NavSatFix", "imu": "sensor_msgs/msg/Imu",
            "imu_rpy": "geometry_msgs/msg/Vector3Stamped", "labels": "sensor_msgs/msg/CompressedImage",
            "image": "sensor_msgs/msg/CompressedImage", "wheel": "geometry_msgs/msg/TwistStamped",
            "steering": "hybridtrack_msgs/msg/SteeringCommand", "run": "std_msgs/msg/String"}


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
        runs = [c for c in reader.connections if c.topic == topics.run and c.msgtype == EXPECTED["run"]]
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
    return reader, types, meta


def _read(path: Path, reader, topics: Topics, wanted: set[str]) -> list:
    events = []
    try:
        conns = [c for c in reader.connections if c.topic in wanted]
        rank = {topics.wheel: BUS, topics.steering: DRIVEN}
        for seq, (conn, ts, raw) in enumerate(reader.messages(connections=conns)):
            events.append((ts, rank.get(conn.topic, SENSOR), seq, conn.topic, reader.deserialize(raw, conn.msgtype)))
    except Exception as exc:  # noqa: BLE001
        raise BagError(f"bag {path}: cannot be read ({type(exc).__name__}: {exc})") from exc
    events.sort(key=lambda e: (e[0], e[1], e[2]))
    return events


def _navsat_fix(msg, t: float, zone: int):
    """A NavSatFix as our GnssFix: status GBAS (RTK) as fix quality 4, SBAS 2, a fix 1, none 0; HDOP
    from the horizontal variance as sigma = 1.5 m x HDOP (the recorder's convention), 99.9 unknown."""
    from hybridtrack.sensors.nmea import GnssFix

    quality = {-1: 0, 0: 1, 1: 2, 2: 4}.get(int(msg.status.status), 0)
    var = float(msg.position_covariance[0]) if msg.position_covariance_type > 0 else -1.0
    hdop = math.sqrt(var) / 1.5 if var > 0.0 else 99.9
    ok = quality > 0 and math.isfinite(msg.latitude) and math.isfinite(msg.longitude)
    fix = GnssFix(time_of_day=t % 86400.0, lat=msg.latitude if ok else None, lon=msg.longitude if ok else None,
                  quality=quality, hdop=hdop, satellites=0, stamp=t)
    return replace(fix, utm=fix_to_utm(fix, zone)) if ok else fix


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
           topics: Topics = TOPICS, vehicle: VehicleParams = IONIQ_ELECTRIC_2020) -> ReplayResult:
    """Run ``trackers`` (default: the recorded run's driver and shadows) open loop on the bag.

    ``scenario``: the map the GPS trackers follow (a Scenario, a name or a file); default: the one
    the bag says it was recorded on. Under one BLAS thread, as bench and campaign drive
    (scale.executor.run_task): the trackers' matrices are tiny.
    """
    with threadpool_limits(limits=1):
        return _replay(bag, trackers, scenario, perception, topics, vehicle)


def _replay(bag: str | Path, trackers: list[str] | None, scenario, perception: str, topics: Topics,
            vehicle: VehicleParams) -> ReplayResult:
    from hybridtrack.maps.scenario import Scenario, load_scenario
    from hybridtrack.sim.perception import make_frame_pipeline
    from hybridtrack.sim.simulator import safe_command
    from hybridtrack.trackers.registry import make_tracker, resolve

    path = Path(bag)
    reader, types, meta = _open(path, topics)
    try:  # (one reader: opening a bag parses its type definitions)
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
        needs = set().union(*(t.needs for t in built.values()))
        found = sorted(types)
        gnss_key = "nmea" if topics.nmea in types or topics.fix not in types else "fix"  # NMEA, else NavSatFix
        camera_key = "image" if perception == "enet" else "labels"  # camera images through ENet-SAD, or labels
        keys = ["wheel", "steering"] + ([gnss_key] if "gnss" in needs else []) + (["imu", "imu_rpy"] if "imu" in needs
                                                                                   else []) \
            + ([camera_key] if "camera" in needs else [])
        by_topic: dict[str, str] = {}
        for key in keys:
            topic = getattr(topics, key)
            if topic in by_topic:
                raise BagError(f"topics {by_topic[topic]} and {key} are both {topic}")
            by_topic[topic] = key
            if topic in types and types[topic] != EXPECTED[key]:
                raise BagError(f"bag {path}: {topic} ({key}) is {types[topic]}, not {EXPECTED[key]}")
        required = {getattr(topics, k) for k in keys if k not in ("steering", "imu_rpy")}
        missing = sorted(required - set(types))
        if missing:
            raise BagError(f"bag {path} lacks {', '.join(missing)} (needed by {', '.join(names)}); "
                           f"its topics: {', '.join(found)}")
        events = _read(path, reader, topics, set(by_topic))
    finally:
        reader.close()
    camera = getattr(topics, camera_key)

    simulated = meta.get("recorder") == "hybridtrack sim"
    dt = float(meta.get("dt", 0.0)) if simulated else 0.0
    zone = scenario.utm_zone if scenario is not None else int(meta.get("utm_zone", 52))

    def clock(t: float) -> float:  # the simulator's times are tick * dt: rebuilt exactly from the nanoseconds
        return round(t / dt) * dt if dt > 0.0 else t

    pipeline = make_frame_pipeline(vehicle, perception) if camera in by_topic else None
    for trk in built.values():
        trk.reset(0.0)
    reader = NmeaReader()
    latest_fix = latest_imu = latest_lanes = None
    yaw_rates: dict[int, float] = {}
    has_rpy = topics.imu_rpy in by_topic and topics.imu_rpy in types
    traces = {n: TrackerTrace() for n in names}
    next_due = dict.fromkeys(names, -math.inf)
    driven_t, driven_s = [], []
    driven = 0.0
    counts = {"camera images undecodable": 0, "nmea rejected": 0, "time jumps": 0, "out of order": 0,
              "non-finite values": 0}
    last_stamp: dict[str, int] = {}
    last_bus = None
    errors: dict[str, str] = {}
    ticks = 0
    import cv2

    from hybridtrack.sensors.camera import LaneFrame

    # our recorder's label images decode in 0.1 ms (png.py); any other image is decoded one thread ahead
    # of its use (cv2 releases the GIL, and needs 1-2 ms a frame), a few at a time
    images = [k for k, e in enumerate(events) if e[3] == camera]
    pool, decoded, ahead = ThreadPoolExecutor(DECODERS), {}, 0

    def decode(k: int):
        data = bytes(events[k][4].data)
        if perception != "enet" and (img := decode_png(data)) is not None:
            return img
        try:
            img = cv2.imdecode(np.frombuffer(data, np.uint8),
                               cv2.IMREAD_COLOR if perception == "enet" else cv2.IMREAD_UNCHANGED)
        except cv2.error:
            return None
        shape_ok = img is not None and (img.ndim == 3 if perception == "enet" else img.ndim == 2)
        return img if shape_ok else None  # a wrong kind of image is an undecodable one

    ours = perception != "enet" and bool(images) and decode_png(bytes(events[images[0]][4].data)) is not None

    for k, (ts, _, _, topic, msg) in enumerate(events):
        t = clock(ts * 1e-9)
        stamp_ns = getattr(getattr(msg, "header", None), "stamp", None)
        if stamp_ns is not None:
            ns = stamp_ns.sec * 1_000_000_000 + stamp_ns.nanosec
            if ns < last_stamp.get(topic, -1):
                counts["out of order"] += 1  # counted; the message is still the latest one to arrive
            last_stamp[topic] = ns
        key = by_topic[topic]
        if key == "fix":
            latest_fix = _navsat_fix(msg, t, zone)
        elif key == "nmea":
            before = reader.rejected
            fix = reader.feed(msg.sentence)
            if reader.rejected > before:
                latest_fix = None  # as the simulator's driver: no trusted fix until a good one arrives
            if fix is not None:
                utm = fix_to_utm(fix, zone) if fix.has_position else None
                latest_fix = replace(fix, stamp=sim_time_of(fix) if simulated else t, utm=utm)
            latest_fix = reader.with_rmc(latest_fix)  # its epoch's RMC (the Doppler course), as the simulator does
        elif key == "imu":
            if has_rpy:
                yaw_rates[ns] = msg.angular_velocity.z
            else:
                q = msg.orientation
                latest_imu = ImuSample(stamp=clock(seconds(msg.header.stamp)), yaw=2.0 * math.atan2(q.z, q.w),
                                       yaw_rate=msg.angular_velocity.z)
        elif key == "imu_rpy":
            rate = yaw_rates.pop(ns, None)
            if rate is not None:
                latest_imu = ImuSample(stamp=clock(seconds(msg.header.stamp)), yaw=msg.vector.z, yaw_rate=rate)
        elif key == camera_key:
            if ours:
                pixels = decode(k)
            else:
                while ahead < len(images) and len(decoded) < DECODE_AHEAD:
                    decoded[images[ahead]] = pool.submit(decode, images[ahead])
                    ahead += 1
                pixels = decoded.pop(k).result()
            if pixels is None:
                counts["camera images undecodable"] += 1
                continue
            stamp = clock(seconds(msg.header.stamp))
            frame = (LaneFrame(stamp=stamp, labels=None, lines_visible=0, image=pixels) if perception == "enet"
                     else LaneFrame(stamp=stamp, labels=pixels, lines_visible=0))
            latest_lanes = pipeline(frame)
        elif key == "steering":
            if not math.isfinite(msg.steer):
                counts["non-finite values"] += 1
                continue
            driven = msg.steer
            driven_t.append(t)
            driven_s.append(driven)
        elif key == "wheel":
            ticks += 1
            if not math.isfinite(msg.twist.linear.x):
                counts["non-finite values"] += 1  # the trackers refuse it: no command this cycle
            if last_bus is not None and t - last_bus > JUMP:
                counts["time jumps"] += 1
            last_bus = t
            obs = Observation(t=t, speed=msg.twist.linear.x, gnss=latest_fix, imu=latest_imu, lanes=latest_lanes,
                              truth=None, last_steer=driven)
            for name, trk in built.items():
                if t + 1e-9 < next_due[name]:
                    continue
                due = next_due[name]
                next_due[name] = (t if due == -math.inf else due) + 1.0 / trk.rate_hz
                try:
                    cmd = safe_command(trk, obs)
                except Exception as exc:  # noqa: BLE001 - a tracker's bug: its trace stops, the others go on
                    errors.setdefault(name, f"{type(exc).__name__}: {exc}")
                    cmd = SteeringCommand(None, source=name, reason="crashed")
                tr = traces[name]
                tr.t.append(t)
                tr.steer.append(cmd.steer if cmd.ok else math.nan)
                tr.source.append(cmd.source)
                tr.reason.append(cmd.reason)
                signals = getattr(trk, "signals", None)
                if signals is not None:  # the observer's choice and its three signals, each cycle
                    tr.choice.append((getattr(trk, "active", None) or "", *signals))
    pool.shutdown()
    seen = {e[3] for e in events}
    for topic in sorted(required - seen):
        counts[f"no messages on {topic}"] = 1
    if ticks == 0:
        raise BagError(f"bag {path}: no {topics.wheel} messages, so no control instants")
    counts["nmea rejected"] = reader.rejected
    return ReplayResult(bag=str(path), meta=meta, scenario=scenario.name if scenario is not None else None,
                        topics=found, ticks=ticks, traces=traces,
                        driven=(np.asarray(driven_t), np.asarray(driven_s)),
                        switches={n: [sw for sw in getattr(t, "switches", []) if sw["from"] is not None]
                                  for n, t in built.items() if hasattr(t, "switches")},
                        counts=counts, errors=errors)

"""The track of a recorded drive, read from a ROS 2 bag or an NMEA log, and the Lanelet2 lane along
it (``hybridtrack maps from-track``; the lane's geometry and checks are ``maps.from_track``'s).

A fix's time is its measurement time: a NavSatFix's header stamp, an NMEA fix's GGA UTC time of
day (past midnight carried on). A fix without a position (NavSatFix status NO_FIX or a non-finite
latitude, longitude; GGA quality 0) and an NMEA line that does not parse are left out and counted.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hybridtrack.maps.from_track import (
    CUTOFF_M,
    DEFAULT_WIDTH_M,
    EXTEND_M,
    Track,
    TrackError,
    TrackLane,
    lane_from_track,
)

NAVSATFIX, SENTENCE = "sensor_msgs/msg/NavSatFix", "nmea_msgs/msg/Sentence"


def read_track(path: str | Path, topic: str | None = None) -> Track:
    """The fixes of a bag (a folder or .mcap/.db3: its one NavSatFix topic, else its one NMEA topic;
    ``topic`` picks among several) or of a plain NMEA log."""
    p = Path(path)
    if not p.exists():
        raise TrackError(f"{path}: no such file or folder")
    if p.is_file() and p.suffix not in (".mcap", ".db3"):
        if topic is not None:
            raise TrackError(f"{path} is an NMEA log: it has no topics (--topic)")
        try:
            lines = p.read_text(encoding="ascii", errors="replace").splitlines()
        except OSError as exc:
            raise TrackError(f"NMEA log {path}: cannot be read ({exc.strerror})") from exc
        return _nmea_track(str(p), lines)
    return _bag_track(p, topic)


def _nmea_track(source: str, lines) -> Track:
    from hybridtrack.sensors.nmea import NmeaReader

    reader = NmeaReader()
    t, lat, lon = [], [], []
    no_fix = 0
    day, last = 0.0, None
    for line in lines:
        fix = reader.feed(line)
        if fix is None:
            continue
        if last is not None and fix.time_of_day < last - 43200.0:
            day += 86400.0  # past midnight
        last = fix.time_of_day
        if not fix.has_position:
            no_fix += 1
            continue
        t.append(fix.time_of_day + day)
        lat.append(fix.lat)
        lon.append(fix.lon)
    skipped = {}
    if no_fix:
        skipped["fixes without a position (GGA quality 0)"] = no_fix
    if reader.rejected:
        skipped[f"NMEA lines rejected (last: {reader.last_error})"] = reader.rejected
    return Track(source, np.array(t, dtype=float), np.array(lat, dtype=float), np.array(lon, dtype=float), skipped)


def _bag_track(path: Path, topic: str | None) -> Track:
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as exc:
        raise TrackError("ROS 2 bags need the rosbags package: pip install 'hybridtrack[bags]'") from exc
    from hybridtrack.bags.messages import typestore

    try:
        with AnyReader([path], default_typestore=typestore()) as reader:
            types = {c.topic: c.msgtype for c in reader.connections}
            if topic is not None:
                if topic not in types:
                    raise TrackError(f"bag {path} has no topic {topic}; its topics: {', '.join(sorted(types))}")
                if types[topic] not in (NAVSATFIX, SENTENCE):
                    raise TrackError(f"bag {path}: {topic} is {types[topic]}, not {NAVSATFIX} or {SENTENCE}")
                chosen = topic
            else:
                chosen = _one_topic(path, types)
            conns = [c for c in reader.connections if c.topic == chosen]
            msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]
    except TrackError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags' errors for a truncated or foreign file vary
        raise TrackError(f"bag {path}: cannot be read ({type(exc).__name__}: {exc})") from exc
    source = f"bag {path}, topic {chosen}"
    if types[chosen] == SENTENCE:
        return _nmea_track(source, [m.sentence for m in msgs])
    t, lat, lon = [], [], []
    no_fix = 0
    for m in msgs:
        ok = m.status.status >= 0 and math.isfinite(m.latitude) and math.isfinite(m.longitude)
        if not ok:
            no_fix += 1
            continue
        t.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)
        lat.append(m.latitude)
        lon.append(m.longitude)
    skipped = {"fixes without a position (status NO_FIX or not finite)": no_fix} if no_fix else {}
    return Track(source, np.array(t, dtype=float), np.array(lat, dtype=float), np.array(lon, dtype=float), skipped)


def _one_topic(path: Path, types: dict[str, str]) -> str:
    for kind in (NAVSATFIX, SENTENCE):
        found = sorted(t for t, k in types.items() if k == kind)
        if len(found) == 1:
            return found[0]
        if len(found) > 1:
            raise TrackError(f"bag {path} has {len(found)} {kind} topics ({', '.join(found)}): choose one with --topic")
    raise TrackError(f"bag {path} has no {NAVSATFIX} or {SENTENCE} topic; its topics: {', '.join(sorted(types))}")


def from_track(path: str | Path, out: str | Path, width_m: float = DEFAULT_WIDTH_M, cutoff_m: float = CUTOFF_M,
               marking: str = "dashed", topic: str | None = None,
               extend_m: float = EXTEND_M) -> tuple[TrackLane, tuple[int, int]]:
    """Read the track of ``path``, draw its lane and write it as Lanelet2 OSM to ``out``; the lane
    and its route (the first and last lanelet ids)."""
    from hybridtrack.maps.lanelet import export_hdmap

    track = read_track(path, topic)
    lane = lane_from_track(track, width_m, cutoff_m, marking, extend_m)
    first_last = export_hdmap(lane.hdmap, f"{Path(str(path)).name} (from-track)", out)
    return lane, first_last

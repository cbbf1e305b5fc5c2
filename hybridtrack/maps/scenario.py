"""Scenarios as YAML data files: road, lanes, markings, tags, GNSS zones, speed profile, start.

A file given by path works exactly like a built-in (``hybridtrack/maps/scenarios/*.yaml``).
Every key is checked; an error names the file, the key and the problem. See
``docs/scenarios.md`` for the format.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hybridtrack.errors import ScenarioError, UnknownNameError
from hybridtrack.faults.model import Fault, parse_faults
from hybridtrack.geo import DEFAULT_UTM_ZONE, wgs84_to_utm
from hybridtrack.maps.geometry import SAMPLE_SPACING, Segment, integrate
from hybridtrack.maps.hdmap import MARKING_CODES, ROAD_TAGS, Boundary, HDMap, LaneLayout
from hybridtrack.units import kmh_to_mps

GNSS_QUALITIES = (0, 1, 2, 4, 5)  # GGA fix quality: none, GPS, DGPS, RTK fixed, RTK float
MARKING_WHICH = ("all", "left", "right", "center", "curb_right", "curb_left", "lane")
MAX_ROAD_LENGTH = 50_000.0  # [m] a scenario's road (0.1 m samples: 500 000 of them)
MIN_ROAD_LENGTH = 1.0  # [m] a shorter road has no room for the car's start (at most 1 m before its end)
MAX_LANES = 8  # per direction


@dataclass(frozen=True)
class Zone:
    start: float  # [m] station
    end: float  # [m] station


@dataclass(frozen=True)
class GnssZone(Zone):
    """A stretch of degraded GNSS: the receiver reports ``quality`` and ``hdop``, drifts or freezes."""

    quality: int = 1
    hdop: float = 5.0
    drift: float = 0.3  # [m/s] random-walk speed of the position error inside the zone
    freeze: bool = False  # the receiver repeats its last position


@dataclass(frozen=True)
class Start:
    s: float = 0.0  # [m] station of the rear axle
    lateral: float = 0.0  # [m] offset from the ideal path (+ = left)
    yaw: float = 0.0  # [rad] relative to the path
    speed: float | None = None  # [m/s]; None = the speed profile there


@dataclass
class Scenario:
    name: str
    description: str
    source: str  # file it came from
    hdmap: HDMap
    gnss_zones: list[GnssZone]
    start: Start
    parts: list[tuple[str, float, float]] = field(default_factory=list)  # (name, start s, end s)
    notes: list[str] = field(default_factory=list)  # what loading decided or dropped (a map's), for the user
    map_ref: dict | None = None  # a route through a Lanelet2 map: {"file", "route": [from, to], "origin"}
    faults: tuple[Fault, ...] = ()  # fault events written into the file (its ``faults:`` key, docs/faults.md)

    @property
    def utm_zone(self) -> int:
        return self.hdmap.utm_zone

    @property
    def bank(self) -> np.ndarray:  # (N,) [rad] road bank angle
        return self.hdmap.bank

    def speed_at(self, s: float) -> float:
        return float(self.hdmap.speed_limit[self.hdmap.index(s)])

    def gnss_zone_at(self, s: float) -> GnssZone | None:
        for z in self.gnss_zones:
            if z.start <= s < z.end:
                return z
        return None


# ---------------------------------------------------------------------------------------------
# validation helpers


class _Checker:
    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, problem: str):
        raise ScenarioError(f"scenario file {self.source}: key '{key}': {problem}")

    def mapping(self, value: Any, key: str, required: set[str], optional: set[str]) -> dict:
        if not isinstance(value, dict):
            self.fail(key, f"must be a mapping, got {type(value).__name__}")
        unknown = set(value) - required - optional
        if unknown:
            valid = ", ".join(sorted(required | optional))
            self.fail(f"{key}.{sorted(unknown)[0]}" if key else sorted(unknown)[0],
                      f"unknown key (valid keys: {valid})")
        missing = required - set(value)
        if missing:
            self.fail(f"{key}.{sorted(missing)[0]}" if key else sorted(missing)[0], "missing required key")
        return value

    def number(self, d: dict, name: str, key: str, *, default=None, positive=False, nonneg=False,
               integer=False, lo=None, hi=None) -> float:
        full = f"{key}.{name}" if key else name
        if name not in d:
            if default is None:
                self.fail(full, "missing required key")
            return default
        v = d[name]
        if isinstance(v, bool) or not isinstance(v, int | float):
            self.fail(full, f"must be a number, got {v!r}")
        if not math.isfinite(v):
            self.fail(full, f"must be finite, got {v!r}")
        if integer and int(v) != v:
            self.fail(full, f"must be an integer, got {v!r}")
        if positive and v <= 0:
            what = "radius" if name == "radius" else "value"
            self.fail(full, f"must be > 0, got {v!r} (a {what} cannot be zero or negative)")
        if nonneg and v < 0:
            self.fail(full, f"must be >= 0, got {v!r}")
        if lo is not None and v < lo:
            self.fail(full, f"must be >= {lo}, got {v!r}")
        if hi is not None and v > hi:
            self.fail(full, f"must be <= {hi}, got {v!r}")
        return int(v) if integer else float(v)

    def choice(self, d: dict, name: str, key: str, options, default=None):
        full = f"{key}.{name}" if key else name
        v = d.get(name, default)
        if v is None:
            self.fail(full, "missing required key")
        if v not in options:
            self.fail(full, f"must be one of {', '.join(map(str, options))}, got {v!r}")
        return v

    def zones(self, d: dict, name: str, fields: set[str], required: set[str] | None = None) -> list[dict]:
        items = d.get(name, [])
        if not isinstance(items, list):
            self.fail(name, f"must be a list, got {type(items).__name__}")
        out = []
        for i, z in enumerate(items):
            key = f"{name}[{i}]"
            self.mapping(z, key, (required or set()) | {"from", "to"}, fields)
            a = self.number(z, "from", key, nonneg=True)
            b = self.number(z, "to", key, nonneg=True)
            if b <= a:
                self.fail(f"{key}.to", f"must be greater than 'from' ({a}), got {b}")
            out.append(z)
        return out


# ---------------------------------------------------------------------------------------------
# loading

_TOP_KEYS = {"name", "description", "origin", "lanes", "layout", "road", "markings", "tags", "corridor",
             "gnss", "speed", "start", "bank", "parts", "faults"}


def builtin_names() -> list[str]:
    folder = resources.files("hybridtrack.maps") / "scenarios"
    names = [p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml")]
    order = ["straight", "slight_curve", "steep_curve", "junctions", "roundabout", "intersection",
             "tunnel", "circuit", "shuttle"]
    return sorted(names, key=lambda n: (order.index(n) if n in order else len(order), n))


def _read(name_or_path: str) -> tuple[dict, str]:
    path = Path(name_or_path)
    if name_or_path in builtin_names():
        ref = resources.files("hybridtrack.maps") / "scenarios" / f"{name_or_path}.yaml"
        text, source = ref.read_text(encoding="utf-8"), f"{name_or_path}.yaml (built-in)"
    elif path.suffix in (".yaml", ".yml") or path.exists() or "/" in name_or_path:
        if not path.is_file():
            raise ScenarioError(f"scenario file {name_or_path}: no such file")
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ScenarioError(f"scenario file {name_or_path}: cannot be read ({exc.strerror})") from exc
        source = str(path)
    else:
        raise UnknownNameError("scenario", name_or_path, builtin_names())
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"scenario file {source}: not valid YAML ({exc})") from exc
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario file {source}: the top level must be a mapping of keys")
    return data, source


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name, or a scenario file by path.

    Examples
    --------
    >>> sc = load_scenario("straight")
    >>> sc.name, round(sc.hdmap.length)
    ('straight', 200)
    """
    data, source = _read(str(name_or_path))
    return _build(data, source)


def build_scenario(data: dict, source: str = "<dict>") -> Scenario:
    """A scenario from the mapping a scenario file holds (docs/scenarios.md), checked as a file
    is; ``source`` names it in error messages.

    Examples
    --------
    >>> sc = build_scenario({"name": "mine", "origin": {"lat": 35.7, "lon": 128.45, "heading_deg": 0},
    ...                      "lanes": {"width": 3.5, "same_direction": 1, "opposing": 1, "ego": 1},
    ...                      "road": [{"type": "straight", "length": 100}], "speed": [{"from": 0, "kmh": 30}]})
    >>> round(sc.hdmap.length), sc.hdmap.utm_zone
    (100, 52)
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario {source}: the top level must be a mapping of keys, got {type(data).__name__}")
    return _build(data, source)


def _segments(chk: _Checker, road: Any) -> list[Segment]:
    if not isinstance(road, list) or not road:
        chk.fail("road", "must be a non-empty list of segments (the road is empty)")
    segs = []
    for i, seg in enumerate(road):
        key = f"road[{i}]"
        if not isinstance(seg, dict):
            chk.fail(key, "must be a mapping with a 'type'")
        kind = chk.choice(seg, "type", key, ("straight", "arc", "clothoid"))
        if kind == "straight":
            chk.mapping(seg, key, {"type", "length"}, set())
            segs.append(Segment.straight(chk.number(seg, "length", key, positive=True)))
        elif kind == "arc":
            chk.mapping(seg, key, {"type", "radius", "angle_deg", "turn"}, set())
            radius = chk.number(seg, "radius", key, positive=True)
            angle = chk.number(seg, "angle_deg", key, positive=True)
            turn = chk.choice(seg, "turn", key, ("left", "right"))
            segs.append(Segment.arc(radius, math.radians(angle), turn))
        else:
            chk.mapping(seg, key, {"type", "length", "curvature_start", "curvature_end"}, set())
            length = chk.number(seg, "length", key, positive=True)
            k0 = chk.number(seg, "curvature_start", key, lo=-1.0, hi=1.0)
            k1 = chk.number(seg, "curvature_end", key, lo=-1.0, hi=1.0)
            segs.append(Segment.clothoid(length, k0, k1))
    total = sum(seg.length for seg in segs)
    if total > MAX_ROAD_LENGTH:
        chk.fail("road", f"is {total:.4g} m long; a scenario's road may be at most {MAX_ROAD_LENGTH:g} m")
    if segs and total < MIN_ROAD_LENGTH:
        chk.fail("road", f"is {total:.4g} m long; a scenario's road is at least {MIN_ROAD_LENGTH:g} m")
    return segs


def _layout(chk: _Checker, d: Any, key: str) -> LaneLayout:
    extra = {"from", "to"} if key.startswith("layout") else set()
    chk.mapping(d, key, {"width"}, {"same_direction", "opposing", "ego"} | extra)
    width = chk.number(d, "width", key, positive=True, hi=10.0)
    same = chk.number(d, "same_direction", key, default=1, integer=True, hi=MAX_LANES)
    if same < 1:
        chk.fail(f"{key}.same_direction", f"lane count must be at least 1, got {same}")
    opp = chk.number(d, "opposing", key, default=1, integer=True, nonneg=True, hi=MAX_LANES)
    ego = chk.number(d, "ego", key, default=1, integer=True)
    if not 1 <= ego <= same:
        chk.fail(f"{key}.ego", f"must be between 1 (rightmost) and same_direction ({same}), got {ego}")
    return LaneLayout(width=width, same_direction=same, opposing=opp, ego=ego)


def _flatten_parts(chk: _Checker, data: dict) -> dict:
    """A scenario made of other scenarios: their roads chained, their zones shifted along."""
    parts = data["parts"]
    if not isinstance(parts, list) or not parts:
        chk.fail("parts", "must be a non-empty list of scenario names or files")
    merged: dict[str, Any] = {k: [] for k in ("road", "layout", "markings", "tags", "corridor", "gnss",
                                              "speed", "bank")}
    merged["part_names"] = []
    offset = 0.0
    for i, part in enumerate(parts):
        if not isinstance(part, str):
            chk.fail(f"parts[{i}]", f"must be a scenario name or file, got {part!r}")
        sub, sub_source = _read(part)
        if "parts" in sub:
            chk.fail(f"parts[{i}]", f"{part} is itself made of parts; nest one level only")
        if sub.get("faults"):
            chk.fail(f"parts[{i}]", f"{part} has faults: write them in the file made of the parts (a fault's "
                     "time is of the whole drive)")
        sub_chk = _Checker(sub_source)
        sub_chk.mapping(sub, "", {"name", "origin", "road", "lanes"}, _TOP_KEYS - {"parts"})
        length = sum(s.length for s in _segments(sub_chk, sub["road"]))
        merged["road"].extend(sub["road"])
        merged["layout"].append({**sub["lanes"], "from": offset, "to": offset + length})
        for name in ("markings", "tags", "corridor", "gnss", "bank", "layout"):
            for z in sub.get(name, []):
                merged[name].append({**z, "from": z["from"] + offset, "to": z["to"] + offset})
        for z in sub.get("speed", []):
            merged["speed"].append({**z, "from": z["from"] + offset})
        merged["part_names"].append((sub["name"], offset, offset + length))
        offset += length
    first = _read(parts[0])[0]
    merged["lanes"] = first["lanes"]
    return merged


def _build(data: dict, source: str) -> Scenario:
    chk = _Checker(source)
    if "map" in data:
        return _build_map(chk, data, source)
    if "parts" in data:
        chk.mapping(data, "", {"name", "origin", "parts"}, {"description", "start", "faults"})
        data = {**data, **_flatten_parts(chk, data)}
    else:
        chk.mapping(data, "", {"name", "origin", "road", "lanes"}, _TOP_KEYS - {"parts"})
    name = data["name"]
    if not isinstance(name, str) or not name:
        chk.fail("name", "must be a non-empty string")
    origin = chk.mapping(data["origin"], "origin", {"lat", "lon", "heading_deg"}, {"utm_zone"})
    lat = chk.number(origin, "lat", "origin", lo=-80.0, hi=84.0)
    lon = chk.number(origin, "lon", "origin", lo=-180.0, hi=180.0)
    heading = math.radians(chk.number(origin, "heading_deg", "origin"))
    zone = chk.number(origin, "utm_zone", "origin", default=DEFAULT_UTM_ZONE, integer=True, lo=1, hi=60)
    x0, y0 = wgs84_to_utm(lat, lon, zone)

    segs = _segments(chk, data["road"])
    route = integrate(segs, x0, y0, heading)
    n = len(route.s)
    s = route.s

    def span(z):
        return (s >= z["from"]) & (s < z["to"])

    # lanes: one default layout, overridden by layout zones
    base = _layout(chk, data["lanes"], "lanes")
    layout_idx = np.zeros(n, dtype=int)
    layouts = [base]
    for i, z in enumerate(chk.zones(data, "layout", {"width", "same_direction", "opposing", "ego"}, {"width"})):
        layouts.append(_layout(chk, z, f"layout[{i}]"))
        layout_idx[span(z)] = len(layouts) - 1

    lane_width = np.array([layouts[k].width for k in layout_idx])
    corridor_left = np.array([layouts[k].corridor[0] for k in layout_idx])
    corridor_right = np.array([layouts[k].corridor[1] for k in layout_idx])
    for i, z in enumerate(chk.zones(data, "corridor", {"left", "right"}, {"left", "right"})):
        key = f"corridor[{i}]"
        m = span(z)
        corridor_left[m] = chk.number(z, "left", key, positive=True)
        corridor_right[m] = chk.number(z, "right", key, positive=True)

    # boundaries per run of constant layout, with default markings
    marking_zones = chk.zones(data, "markings", {"which", "type"}, {"type"})
    for i, z in enumerate(marking_zones):
        chk.choice(z, "type", f"markings[{i}]", tuple(MARKING_CODES))
        chk.choice(z, "which", f"markings[{i}]", MARKING_WHICH, default="all")
    boundaries: list[Boundary] = []
    change = np.flatnonzero(np.diff(layout_idx)) + 1
    runs = np.split(np.arange(n), change)
    for run in runs:
        lay = layouts[layout_idx[run[0]]]
        # extend each run by one sample so consecutive runs of the same boundary join
        idx = run if run[-1] == n - 1 else np.append(run, run[-1] + 1)
        for off, kind, role in lay.boundaries():
            default = "dashed" if kind == "lane" else "solid"
            marking = np.full(len(idx), MARKING_CODES[default], dtype=np.uint8)
            for z in marking_zones:
                if _selects(z.get("which", "all"), off, kind, role, lay.width):
                    m = (s[idx] >= z["from"]) & (s[idx] < z["to"])
                    marking[m] = MARKING_CODES[z["type"]]
            pts = np.column_stack([route.x[idx] - off * np.sin(route.yaw[idx]),
                                   route.y[idx] + off * np.cos(route.yaw[idx])])
            side = 1 if abs(off - lay.width / 2) < 1e-6 else -1 if abs(off + lay.width / 2) < 1e-6 else 0
            boundaries.append(Boundary(points=pts, s=s[idx], marking=marking, kind=kind, offset=off, role=role,
                                       side=side))

    tags = {t: np.zeros(n, dtype=bool) for t in ROAD_TAGS}
    for i, z in enumerate(chk.zones(data, "tags", {"tag"}, {"tag"})):
        tags[chk.choice(z, "tag", f"tags[{i}]", ROAD_TAGS)][span(z)] = True

    speed = data.get("speed")
    if not isinstance(speed, list) or not speed:
        chk.fail("speed", "must be a non-empty list of {from, kmh}")
    speed_limit = np.full(n, np.nan)
    for i, z in enumerate(sorted(speed, key=_station_of)):
        key = f"speed[{i}]"
        chk.mapping(z, key, {"from", "kmh"}, set())
        a = chk.number(z, "from", key, nonneg=True)
        speed_limit[s >= a] = kmh_to_mps(chk.number(z, "kmh", key, positive=True, hi=160.0))
    if np.isnan(speed_limit[0]):
        chk.fail("speed[0].from", "the speed profile must start at station 0")

    bank = np.zeros(n)
    for i, z in enumerate(chk.zones(data, "bank", {"deg"}, {"deg"})):
        bank[span(z)] = math.radians(chk.number(z, "deg", f"bank[{i}]", lo=-20.0, hi=20.0))

    gnss = _gnss_zones(chk, data)
    start = _start(chk, data, route.length)

    hdmap = HDMap(route=route, boundaries=boundaries, corridor_left=corridor_left,
                  corridor_right=corridor_right, lane_width=lane_width, tags=tags, speed_limit=speed_limit,
                  utm_zone=zone, bank=bank)
    desc = data.get("description", "")
    return Scenario(name=name, description=str(desc), source=source, hdmap=hdmap, gnss_zones=gnss,
                    start=start, parts=data.get("part_names", []), faults=parse_faults(data.get("faults"), chk.fail))


def _station_of(zone) -> float:
    """A zone's ``from`` to sort by (checked where it is read; a malformed one sorts first)."""
    v = zone.get("from", 0) if isinstance(zone, dict) else 0
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) else 0.0


def _gnss_zones(chk: _Checker, data: dict) -> list[GnssZone]:
    gnss = []
    for i, z in enumerate(chk.zones(data, "gnss", {"quality", "hdop", "drift", "freeze"}, {"quality", "hdop"})):
        key = f"gnss[{i}]"
        gnss.append(GnssZone(
            start=z["from"], end=z["to"],
            quality=chk.choice(z, "quality", key, GNSS_QUALITIES),
            hdop=chk.number(z, "hdop", key, positive=True, hi=99.0),
            drift=chk.number(z, "drift", key, default=0.3, nonneg=True),
            freeze=bool(z.get("freeze", False)),
        ))
    return gnss


def _start(chk: _Checker, data: dict, length: float, default_s: float = 0.0) -> Start:
    st = data.get("start", {})
    chk.mapping(st, "start", set(), {"s", "lateral", "yaw_deg", "kmh"})
    if "kmh" in st:
        chk.number(st, "kmh", "start", nonneg=True, hi=160.0)
    return Start(
        s=chk.number(st, "s", "start", default=default_s, nonneg=True, hi=length - 1.0),
        lateral=chk.number(st, "lateral", "start", default=0.0, lo=-3.0, hi=3.0),
        yaw=math.radians(chk.number(st, "yaw_deg", "start", default=0.0, lo=-45.0, hi=45.0)),
        speed=kmh_to_mps(st["kmh"]) if "kmh" in st else None,
    )


MAP_KEYS = {"name", "description", "map", "gnss", "speed", "start", "faults"}
MIN_START_WIDTH = 2.5  # [m] a route through a map starts where its lane is at least this wide (not in a taper)


def _build_map(chk: _Checker, data: dict, source: str) -> Scenario:
    """A route through a Lanelet2 map with our overlays by station (docs/maps.md)."""
    chk.mapping(data, "", {"name", "map"}, MAP_KEYS)
    spec = chk.mapping(data["map"], "map", {"file", "route"}, {"origin"})
    file = spec["file"]
    if not isinstance(file, str) or not file:
        chk.fail("map.file", "must be the path of a Lanelet2 OSM file")
    path = Path(file)
    if not path.is_absolute() and Path(source).parent != Path("."):
        path = Path(source).parent / path  # relative to the scenario file
    start_id, goal_id = parse_route(spec["route"], lambda problem: chk.fail("map.route", problem))
    origin = None
    if "origin" in spec:
        o = chk.mapping(spec["origin"], "map.origin", {"lat", "lon"}, set())
        origin = (chk.number(o, "lat", "map.origin", lo=-80.0, hi=84.0), chk.number(o, "lon", "map.origin",
                                                                                      lo=-180.0, hi=180.0))
    name = data["name"]
    if not isinstance(name, str) or not name:
        chk.fail("name", "must be a non-empty string")
    return lanelet_scenario(path, start_id, goal_id, origin, name=name, description=str(data.get("description", "")),
                            source=source, overlays=data, chk=chk)


def parse_route(route, fail) -> tuple[int, int]:
    """``FROM_ID:TO_ID`` (or a list of two ids) as two lanelet ids; ``fail(problem)`` raises."""
    parts = route.split(":") if isinstance(route, str) else route
    if not isinstance(parts, list | tuple) or len(parts) != 2:
        fail(f"must be FROM_ID:TO_ID (two lanelet ids), got {route!r}")
    try:
        ids = [int(p) for p in parts]
    except (TypeError, ValueError):
        fail(f"lanelet ids must be integers, got {route!r}")
    return ids[0], ids[1]


def lanelet_scenario(file: str | Path, start_id: int, goal_id: int, origin: tuple[float, float] | None = None, *,
                     name: str | None = None, description: str = "", source: str | None = None,
                     overlays: dict | None = None, chk: _Checker | None = None) -> Scenario:
    """The route from lanelet ``start_id`` to ``goal_id`` through a Lanelet2 map as a scenario;
    ``overlays``: the ``gnss``, ``speed`` and ``start`` keys of a scenario file, by station."""
    from hybridtrack.maps.lanelet import load_lanelet_map, route_hdmap

    m = load_lanelet_map(file, origin)
    hd, notes = route_hdmap(m, m.route(start_id, goal_id))
    source = source or str(file)
    chk = chk or _Checker(source)
    data = overlays or {}
    speed = data.get("speed", [])
    if not isinstance(speed, list):
        chk.fail("speed", "must be a list of {from, kmh}: caps on the map's speed")
    s = hd.route.s
    caps = np.full(len(s), np.inf)  # a profile as in a scenario file: each entry holds up to the next one
    for i, z in enumerate(sorted(speed, key=_station_of)):
        key = f"speed[{i}]"
        chk.mapping(z, key, {"from", "kmh"}, set())
        a = chk.number(z, "from", key, nonneg=True, hi=hd.length)
        caps[s >= a] = kmh_to_mps(chk.number(z, "kmh", key, positive=True, hi=160.0))
    hd.speed_limit[:] = np.minimum(hd.speed_limit, caps)
    wide = np.flatnonzero(hd.lane_width >= MIN_START_WIDTH)
    first = float(s[wide[0]]) if len(wide) else 0.0
    if first > 0.0 and "start" not in data:
        notes.append(f"starts at s = {first:.1f} m, where the lane is {MIN_START_WIDTH} m wide")
    start = _start(chk, data, hd.length, default_s=first)
    gnss = _gnss_zones(chk, data)
    for i, z in enumerate(gnss):
        if z.start >= hd.length:
            chk.fail(f"gnss[{i}].from", f"is beyond the route's end ({hd.length:.1f} m)")
    return Scenario(name=name or f"{Path(file).stem}:{start_id}:{goal_id}", description=description, source=source,
                    hdmap=hd, gnss_zones=gnss, start=start, notes=m.notes + notes,
                    faults=parse_faults(data.get("faults"), chk.fail),
                    map_ref={"file": str(Path(file).resolve()), "route": [start_id, goal_id],
                             "origin": list(origin) if origin else None})


def _selects(which: str, offset: float, kind: str, role: str, width: float) -> bool:
    if which == "all":
        return True
    if which == "left":
        return abs(offset - width / 2) < 1e-6
    if which == "right":
        return abs(offset + width / 2) < 1e-6
    if which == "center":
        return kind == "center"
    if which == "lane":
        return kind == "lane"
    return role == which


__all__ = ["SAMPLE_SPACING", "GnssZone", "Scenario", "Start", "builtin_names", "build_scenario", "lanelet_scenario",
           "load_scenario"]

"""Lanelet2 HD maps: a route through a map as our HD map, and any scenario as a Lanelet2 map.

``load_lanelet_map`` reads an OSM file with Lanelet2 (``loadRobust``: what it cannot build is
dropped and reported), in UTM metres: Autoware's ``local_x``/``local_y`` tags where every node
has them (shifted into UTM with the lat/lon the map also gives), else lat/lon through a UTM
projector. ``route_hdmap`` routes with Lanelet2's routing graph (German traffic rules for a
vehicle, no lane changes) and builds the HD map the simulator, the camera and the trackers read:
the joined centre line (kinks at lanelet joints smoothed, then resampled every
``SAMPLE_SPACING``), every line across the road from the lanelets that share bounds, with its
marking from the line string's ``type``/``subtype``, tags, speed and the lane corridor.
``export_osm`` writes a scenario the other way (``export_hdmap`` any HD map: a lane drawn along a
recorded drive, ``maps/from_track.py``); ``LaneletMap.single_route`` finds the route of a map that
has only one. ``docs/maps.md`` has the rules and their reasons.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hybridtrack.errors import MapError
from hybridtrack.geo import utm_to_wgs84, utm_zone_of, wgs84_to_utm
from hybridtrack.maps.geometry import SAMPLE_SPACING, Polyline
from hybridtrack.maps.hdmap import MARKING_CODES, MARKING_NAMES, ROAD_TAGS, Boundary, HDMap
from hybridtrack.units import kmh_to_mps, wrap_angle

A_LAT_CAP = 2.0  # [m/s^2] the speed in a curve is capped at sqrt(A_LAT_CAP / |kappa|) (map limits are not plans)
KAPPA_RATE_CAP = 0.08  # [1/(m s)] v |dkappa/ds| at most: about half the rate a car of 2.7 m wheelbase steers
# at 0.5 rad/s (docs/maps.md)
MIN_CAP = 1.0  # [m/s] the caps never ask for less
CAP_AHEAD = 10.0  # [m] the curve cap holds from this far before the curvature that sets it
DENSIFY = 1.0  # [m] the joined centre line is resampled this often before it is smoothed and splined
DENSIFY_SLACK = 1e-4  # [-] a segment up to this fraction longer than the step is not cut (_densify)
SMOOTHING = 1.0  # [m^3] lambda of the penalised spline through a centre line the file does not give itself
KINK_DEG = 1.0  # [deg] heading jump at a lanelet joint beyond what its neighbours turn: a kink
KINK_HALF = 3.0  # [m] a kink is replaced by a cubic (Hermite) curve over this far on either side
SHOULDER = 1.0  # [m] the corridor reaches this far past an open edge (no curb, no car lane beyond: _Line)
JOIN_GAP = 0.5  # [m] one lanelet's line continues in the next one's when their ends are this close
MAX_LINES = 4  # lines read across the road on each side of the route lanelet
EXPORT_SPACING = 1.0  # [m] vertex spacing of exported line strings
EXPORT_MAX_LANELET = 50.0  # [m] exported lanelets are cut at least this often
# a lanelet is cut where its speed [m/s], bank [rad] or corridor [m] moves this far from its start value (a map's
# own speed varies continuously with its curvature caps); a scenario file's values are stepwise: cut exactly there
EXPORT_TOLERANCE = (0.05 / 3.6, math.radians(0.05), 0.01, 0.01)
CURB_TYPES = ("curbstone", "road_border")
PAINT_TYPES = ("line_thin", "line_thick")
NOT_ROAD = ("crosswalk", "walkway", "stairs", "rail", "bus_lane_pedestrian")


def _lanelet2():
    try:
        import lanelet2
    except ImportError as exc:  # the maps extra is not installed
        raise MapError("Lanelet2 maps need the lanelet2 package: pip install 'hybridtrack[maps]'") from exc
    return lanelet2


@dataclass
class LaneletMap:
    """A loaded Lanelet2 map, in UTM metres: a point's UTM position is its Lanelet2 position plus
    ``offset``."""

    source: str
    lmap: object  # lanelet2.core.LaneletMap
    utm_zone: int
    offset: tuple[float, float]  # [m] (east, north) of the projector's origin
    frame: str  # "local_x/local_y" or "lat/lon"
    dropped: dict[str, int] = field(default_factory=dict)  # regulatory elements loadRobust dropped, by subtype
    notes: list[str] = field(default_factory=list)  # what the loader decided or dropped, for the user
    roundabouts: set[int] = field(default_factory=set)  # lanelet ids a (dropped) roundabout element names
    centred: set[int] = field(default_factory=set)  # lanelet ids with a centre line of their own in the file
    _graph: object = None
    _rules: object = None
    _rings: dict = field(default_factory=dict)  # lanelet id -> on a ring (see _on_ring), found once

    @property
    def rules(self):
        """German traffic rules for a vehicle (Lanelet2's): what is passable, and the speed limits."""
        if self._rules is None:
            tr = _lanelet2().traffic_rules
            self._rules = tr.create(tr.Locations.Germany, tr.Participants.Vehicle)
        return self._rules

    @property
    def graph(self):
        if self._graph is None:
            self._graph = _lanelet2().routing.RoutingGraph(self.lmap, self.rules)
        return self._graph

    def lanelet(self, ident: int):
        layer = self.lmap.laneletLayer
        if not layer.exists(ident):
            raise MapError(f"map {self.source}: lanelet {ident} does not exist (the map has {len(layer)} lanelets)")
        return layer[ident]

    def route(self, start: int, goal: int) -> list:
        """The lanelets of the shortest route from ``start`` to ``goal`` (ids), lane changes not allowed."""
        a, b = self.lanelet(start), self.lanelet(goal)
        rules = self.rules
        for ll in (a, b):
            if not rules.canPass(ll):
                raise MapError(f"map {self.source}: lanelet {ll.id} is not passable for a vehicle "
                               f"(subtype {_attr(ll, 'subtype', 'none')})")
        if start == goal:
            return [a]
        route = self.graph.getRoute(a, b, 0, False)
        path = route.shortestPath() if route is not None else None
        if path is None or len(path) == 0:
            raise MapError(f"map {self.source}: no route from lanelet {start} to lanelet {goal} "
                           "(without lane changes; is the goal behind the start, or in another lane?)")
        return list(path)

    def single_route(self) -> tuple[int, int]:
        """The map's one route (its first and last lanelet ids), where it has one: the lanelets a
        vehicle may use form one chain, so exactly one of them has no predecessor and one no
        successor (lane changes aside), and the route between them runs through all of them (a
        map from ``maps from-track`` is such a chain). Else a MapError that lists where routes
        may start and end, to choose ``--route FROM_ID:TO_ID`` from."""
        rules, graph = self.rules, self.graph
        usable = [ll for ll in self.lmap.laneletLayer if rules.canPass(ll)]
        starts = sorted(ll.id for ll in usable if len(graph.previous(ll)) == 0)
        ends = sorted(ll.id for ll in usable if len(graph.following(ll)) == 0)
        if len(starts) == 1 and len(ends) == 1 and len(self.route(starts[0], ends[0])) == len(usable):
            return starts[0], ends[0]

        def listed(ids: list[int]) -> str:
            return ", ".join(map(str, ids[:8])) + (f" and {len(ids) - 8} more" if len(ids) > 8 else "") or "none"

        raise MapError(f"map {self.source} has more than one route ({len(usable)} lanelets a vehicle may use; "
                       f"without a predecessor: {listed(starts)}; without a successor: {listed(ends)}): "
                       "give --route FROM_ID:TO_ID")


# --- loading ---

def _float(text: str | None) -> float | None:
    try:
        v = float(text) if text not in (None, "") else None
    except ValueError:
        return None
    return v if v is not None and math.isfinite(v) else None


def load_lanelet_map(path: str | Path, origin: tuple[float, float] | None = None) -> LaneletMap:
    """Load a Lanelet2 OSM file in UTM metres.

    ``origin`` (lat, lon) [deg]: where to place a map that has local coordinates but no lat/lon,
    or the projector's origin for a lat/lon map (default: its first node).
    """
    l2 = _lanelet2()
    from lanelet2.io import Origin
    from lanelet2.projection import UtmProjector

    source = str(path)
    if not Path(path).is_file():
        raise MapError(f"map {source}: no such file")
    try:
        tree = ET.parse(path)
    except (ET.ParseError, OSError) as exc:
        raise MapError(f"map {source}: not a readable OSM XML file ({exc})") from exc
    root = tree.getroot()
    if root.tag != "osm":
        raise MapError(f"map {source}: the root element is <{root.tag}>, not <osm>")
    nodes = root.findall("node")
    if not nodes:
        raise MapError(f"map {source}: it has no nodes")
    notes: list[str] = []
    local = []
    for n in nodes:
        tags = {t.get("k"): t.get("v") for t in n.findall("tag")}
        local.append((_float(tags.get("local_x")), _float(tags.get("local_y"))))
    latlon = [(_float(n.get("lat")), _float(n.get("lon"))) for n in nodes]
    has_local = all(x is not None and y is not None for x, y in local)
    geo = next(((la, lo) for la, lo in latlon if la is not None and lo is not None), None)
    if has_local:  # Autoware's map frame: local_x/local_y, moved into UTM by the lat/lon of a node
        frame = "local_x/local_y"
        if geo is not None:
            k = latlon.index(geo)
            zone = utm_zone_of(geo[1])
            e, n_ = wgs84_to_utm(geo[0], geo[1], zone)
            shift = (e - local[k][0], n_ - local[k][1])
        else:
            lat0, lon0 = origin if origin is not None else (35.70, 128.45)
            zone = utm_zone_of(lon0)
            shift = wgs84_to_utm(lat0, lon0, zone)
            notes.append(f"no node has lat/lon: local (0, 0) placed at {lat0:.5f} N, {lon0:.5f} E (UTM zone {zone})")
        xs = np.array([p[0] for p in local]) + shift[0]
        ys = np.array([p[1] for p in local]) + shift[1]
        if geo is not None and geo[0] < 0:
            raise MapError(f"map {source}: southern-hemisphere maps are not supported yet")
        lats, lons = utm_to_wgs84(xs, ys, zone)
        for n, la, lo in zip(nodes, np.atleast_1d(lats), np.atleast_1d(lons), strict=True):
            n.set("lat", repr(float(la)))  # Lanelet2 orients bounds from the geometry it parses: give it the true one
            n.set("lon", repr(float(lo)))
        fd, tmp = tempfile.mkstemp(suffix=".osm")
        os.close(fd)
        try:
            tree.write(tmp, encoding="utf-8", xml_declaration=True)
            lat0, lon0 = float(np.atleast_1d(lats)[0]), float(np.atleast_1d(lons)[0])
            lmap, errors = _load(l2, tmp, UtmProjector(Origin(lat0, lon0)), source)
        finally:
            os.remove(tmp)
    else:
        frame = "lat/lon"
        if geo is None and origin is None:
            raise MapError(f"map {source}: its nodes have neither lat/lon nor local_x/local_y")
        lat0, lon0 = origin if origin is not None else geo
        if lat0 < 0:
            raise MapError(f"map {source}: southern-hemisphere maps are not supported yet")
        zone = utm_zone_of(lon0)
        lmap, errors = _load(l2, str(path), UtmProjector(Origin(lat0, lon0)), source)
    offset = tuple(float(v) for v in wgs84_to_utm(lat0, lon0, zone))
    dropped: dict[str, int] = {}
    other = []
    for line in errors:
        m = re.search(r"regulatory element of type (\S+) failed", line)
        if m:
            dropped[m.group(1)] = dropped.get(m.group(1), 0) + 1
        elif line.strip() and not line.startswith("Errors ocurred"):
            other.append(line.strip().lstrip("- "))
    if other:  # mostly references to the dropped elements
        notes.append(f"Lanelet2 reported {len(other)} other load errors (first: {other[0]})")
    if dropped:
        notes.append("dropped regulatory elements Lanelet2 cannot build: "
                     + ", ".join(f"{k} x{v}" for k, v in sorted(dropped.items())))
    if len(lmap.laneletLayer) == 0:
        raise MapError(f"map {source}: it has no lanelets")
    roundabouts, centred = set(), set()
    for rel in root.findall("relation"):
        tags = {t.get("k"): t.get("v") for t in rel.findall("tag")}
        if tags.get("type") == "regulatory_element" and tags.get("subtype") == "roundabout":
            roundabouts |= {int(m.get("ref")) for m in rel.findall("member") if m.get("type") == "relation"}
        if tags.get("type") == "lanelet" and any(m.get("role") == "centerline" for m in rel.findall("member")):
            centred.add(int(rel.get("id")))
    return LaneletMap(source=source, lmap=lmap, utm_zone=zone, offset=offset, frame=frame, dropped=dropped,
                      notes=notes, roundabouts=roundabouts, centred=centred)


def _load(l2, path: str, projector, source: str):
    try:
        return l2.io.loadRobust(path, projector)
    except Exception as exc:  # noqa: BLE001 - Lanelet2's C++ errors arrive as RuntimeError and kin
        raise MapError(f"map {source}: Lanelet2 cannot load it ({type(exc).__name__}: {exc})") from exc


# --- the route's geometry ---

def _xy(ls, offset) -> np.ndarray:
    return np.array([(p.x + offset[0], p.y + offset[1]) for p in ls], dtype=float).reshape(-1, 2)


def _centre_line(m: LaneletMap, ll) -> np.ndarray:
    """The lanelet's own centre line where the file gives one; else the midpoints of its two
    bounds taken at the same fraction of their lengths (Lanelet2's computed centre line zigzags
    between the bounds' vertices by several degrees where they are dense)."""
    if ll.id in m.centred:
        return _xy(ll.centerline, m.offset)
    left, right = _xy(ll.leftBound, m.offset), _xy(ll.rightBound, m.offset)
    ul, ur = _arc(left), _arc(right)
    if ul[-1] < 1e-6 or ur[-1] < 1e-6:
        return _xy(ll.centerline, m.offset)
    f = np.union1d(ul / ul[-1], ur / ur[-1])
    pick = [np.column_stack([np.interp(f * u[-1], u, p[:, 0]), np.interp(f * u[-1], u, p[:, 1])])
            for p, u in ((left, ul), (right, ur))]
    return 0.5 * (pick[0] + pick[1])


def _densify(points: np.ndarray, step: float) -> np.ndarray:
    """Insert points on each segment so no segment is longer than ``step`` (by more than DENSIFY_SLACK
    of it); repeated points dropped. The slack keeps a map's own vertices, written ``step`` apart,
    as they are: their lat/lon round to about a micrometre, so half their segments come out a
    micrometre longer, and a vertex put on such a chord's middle lies off the curve by its sagitta
    (0.1 mm at 1 m on an 800 m radius), which the spline through the vertices turns into a
    curvature ripple as large as the curvature."""
    keep = np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 1e-6])
    p = points[keep]
    out = [p[:1]]
    for a, b in zip(p[:-1], p[1:], strict=True):
        k = max(int(math.ceil(math.hypot(*(b - a)) / step - DENSIFY_SLACK)), 1)
        out.append(a + (b - a) * (np.arange(1, k + 1)[:, None] / k))
    return np.concatenate(out)


def _arc(points: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])


def _at(points: np.ndarray, u: np.ndarray, where: float) -> np.ndarray:
    return np.array([np.interp(where, u, points[:, 0]), np.interp(where, u, points[:, 1])])


def _heading(points: np.ndarray, u: np.ndarray, a: float, b: float) -> float:
    d = _at(points, u, b) - _at(points, u, a)
    return math.atan2(d[1], d[0])


def _smooth_kinks(points: np.ndarray, joints: list[float], lengths: list[float]) -> tuple[np.ndarray, int]:
    """Replace the line around each kinked joint (at arc length ``joints[k]``, between lanelets of
    ``lengths[k]`` and ``lengths[k + 1]``) by a cubic Hermite curve from KINK_HALF before to
    KINK_HALF after it (at most 45 % of either lanelet), tangent to the line at both ends. A joint
    is kinked when the heading turns across it (over 1 m each side) by more than KINK_DEG beyond
    what the line turns per metre over the 3 m before and after it."""
    smoothed = 0
    for uj, before, after in sorted(zip(joints, lengths[:-1], lengths[1:], strict=True), reverse=True):
        u = _arc(points)
        half = min(KINK_HALF, 0.45 * before, 0.45 * after)
        if uj - half - 1.0 < 0.0 or uj + half + 1.0 > u[-1] or half < 0.5:
            continue
        jump = wrap_angle(_heading(points, u, uj, uj + 1.0) - _heading(points, u, uj - 1.0, uj))
        rate_in = wrap_angle(_heading(points, u, uj - 2.0, uj - 1.0) - _heading(points, u, uj - 3.0, uj - 2.0))
        rate_out = wrap_angle(_heading(points, u, uj + 2.0, uj + 3.0) - _heading(points, u, uj + 1.0, uj + 2.0))
        if u[-1] < uj + 3.0 or uj < 3.0 or abs(jump - 0.5 * (rate_in + rate_out)) <= math.radians(KINK_DEG):
            continue
        ua, ub = uj - half, uj + half
        a, b = _at(points, u, ua), _at(points, u, ub)
        ta, tb = (a - _at(points, u, ua - 1.0)), (_at(points, u, ub + 1.0) - b)
        ta, tb = ta / max(math.hypot(*ta), 1e-9), tb / max(math.hypot(*tb), 1e-9)
        scale = math.hypot(*(b - a))
        t = np.linspace(0.0, 1.0, max(int(2 * half / 0.25), 4) + 1)[:, None]
        h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
        curve = h00 * a + h10 * scale * ta + h01 * b + h11 * scale * tb
        points = np.concatenate([points[u < ua - 0.5], curve, points[u > ub + 0.5]])  # no vertex crowding an end
        smoothed += 1
    return points, smoothed


def _resample_linear(points: np.ndarray, step: float) -> np.ndarray:
    """Points every ``step`` metres of arc length along the polyline (its end included)."""
    u = _arc(points)
    at = np.arange(0.0, u[-1] - 1e-9, step)
    return np.column_stack([np.interp(np.append(at, u[-1]), u, points[:, k]) for k in (0, 1)])


def _resample(points: np.ndarray) -> Polyline:
    """A cubic spline through the points, sampled every SAMPLE_SPACING metres of its arc length."""
    from scipy.interpolate import make_interp_spline

    u = _arc(points)
    if u[-1] < 2.0 * SAMPLE_SPACING:
        raise MapError(f"the route is too short to drive ({u[-1]:.2f} m)")
    spline = make_interp_spline(u, points, k=3 if len(u) >= 4 else 1)
    fine = np.linspace(0.0, u[-1], int(u[-1] / 0.02) + 2)
    length = _arc(spline(fine))
    total = float(length[-1])
    s = np.arange(int(math.floor(total / SAMPLE_SPACING - 1e-9)) + 1) * SAMPLE_SPACING
    s = np.append(s, total) if total - s[-1] > 1e-9 else s
    uu = np.interp(s, length, fine)
    p, d1 = spline(uu), spline(uu, 1)
    d2 = spline(uu, 2) if len(u) >= 4 else np.zeros_like(d1)
    speed = np.hypot(d1[:, 0], d1[:, 1])
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.maximum(speed, 1e-9) ** 3
    return Polyline(s=s, x=p[:, 0].copy(), y=p[:, 1].copy(), yaw=np.arctan2(d1[:, 1], d1[:, 0]), kappa=kappa)


# --- lines across the road ---

@dataclass
class _Line:
    points: np.ndarray  # (N, 2) UTM, in the route's direction
    marking: str  # MARKING_CODES key
    kind: str  # curb | lane | center
    open_edge: bool = False  # no curb, and beyond it nothing or a lanelet no car uses (a shoulder, a bicycle lane)


def _attr(obj, key: str, default: str = "") -> str:
    attrs = obj.attributes  # Lanelet2's AttributeMap has no get()
    return attrs[key] if key in attrs else default  # noqa: SIM401


def _marking(ls) -> str:
    explicit = _attr(ls, "hybridtrack:marking")
    if explicit in MARKING_CODES:
        return explicit
    kind, sub = _attr(ls, "type"), _attr(ls, "subtype")
    if kind not in PAINT_TYPES:
        return "none"  # curbstone, road_border, virtual or no type: no paint
    return "dashed" if sub == "dashed" else "solid"  # solid, solid_solid, solid_dashed, dashed_solid: paint


def _direction(points: np.ndarray) -> np.ndarray:
    v = points[-1] - points[0]
    return v / max(math.hypot(*v), 1e-9)


def _walk(m: LaneletMap, ll, side: str) -> list[tuple[object, object, bool]]:
    """Lines from the route lanelet's own bound outwards on ``side``: (line string oriented along
    the route, the lanelet beyond it or None, whether that lanelet runs our way). A neighbour is a
    lanelet that shares the line and lies on the far side of it (found by geometry, so either
    direction and either bound role is read right)."""
    layer, zero = m.lmap.laneletLayer, (0.0, 0.0)
    sign = 1.0 if side == "left" else -1.0
    here, bound = ll, (ll.leftBound if side == "left" else ll.rightBound)
    out = []
    for _ in range(MAX_LINES):
        line = _xy(bound, zero)
        plain = bound.invert() if bound.inverted() else bound
        beyond = None
        for o in [*layer.findUsages(plain), *layer.findUsages(plain.invert())]:  # either orientation
            if o.id in (here.id, ll.id) or _attr(o, "subtype") in NOT_ROAD:
                continue
            c = _xy(o.centerline, zero)
            mid = c[len(c) // 2]
            j = min(int(np.argmin(np.hypot(*(line - mid).T))), len(line) - 2)
            t = line[j + 1] - line[j]
            if sign * (t[0] * (mid[1] - line[j][1]) - t[1] * (mid[0] - line[j][0])) > 0.0:
                beyond = o
                break
        if beyond is None:
            out.append((bound, None, False))
            break
        same = float(np.dot(_direction(_xy(beyond.centerline, zero)), _direction(line))) > 0.0
        far = beyond.rightBound if beyond.leftBound.id == plain.id else beyond.leftBound
        if float(np.dot(_direction(_xy(far, zero)), _direction(line))) < 0.0:
            far = far.invert()
        out.append((bound, beyond, same))
        here, bound = beyond, far
    return out


def _lines_at(m: LaneletMap, ll) -> tuple[dict[int, _Line], dict[str, int]]:
    """Every line across the road at a route lanelet, by index (0 the ego lane's right line, 1 its
    left, 2.. further left, -1.. further right), and the indices of the corridor's limits: the
    outermost lines reached across lanelets that run our way and a vehicle may use."""
    lines: dict[int, _Line] = {}
    corridor: dict[str, int] = {}
    rules = m.rules
    for side, first, step in (("left", 1, 1), ("right", 0, -1)):
        inner_same, corridor[side], open_ = True, first, True
        for k, (ls, beyond, same) in enumerate(_walk(m, ll, side)):
            idx = first + step * k
            if beyond is None or _attr(ls, "type") in CURB_TYPES:
                kind = "curb"
            elif inner_same != same:
                kind = "center"
            else:
                kind = "lane"
            lines[idx] = _Line(_xy(ls, m.offset), _marking(ls), kind,
                               open_edge=(beyond is None or not rules.canPass(beyond))
                               and _attr(ls, "type") not in CURB_TYPES)
            open_ = open_ and beyond is not None and same and rules.canPass(beyond)
            if open_:
                corridor[side] = idx + step
            inner_same = same
    corridor = {k: v if v in lines else v - (1 if k == "left" else -1) for k, v in corridor.items()}
    return lines, corridor


def _lateral(route: Polyline, idx: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Signed offsets (+ = left) of points from the route samples ``idx`` (one per point)."""
    dx, dy = points[:, 0] - route.x[idx], points[:, 1] - route.y[idx]
    return -np.sin(route.yaw[idx]) * dx + np.cos(route.yaw[idx]) * dy


def _nearest(route: Polyline, lo: int, hi: int, points: np.ndarray) -> np.ndarray:
    from scipy.spatial import cKDTree

    lo, hi = max(lo, 0), min(hi, len(route.s))
    tree = cKDTree(route.xy[lo:hi])
    return tree.query(points)[1] + lo


# --- the HD map of a route ---

def _lanelet_tags(m: LaneletMap, ll, following_light: bool) -> set[str]:
    tags = set()
    if "turn_direction" in ll.attributes or following_light:
        tags.add("intersection")
    for reg in ll.regulatoryElements:
        if _attr(reg, "subtype") == "right_of_way":
            tags.add("intersection")
    if ll.id in m.roundabouts or _on_ring(m, ll):
        tags.add("roundabout")
    tags |= {t for t in _attr(ll, "hybridtrack:tags").split(",") if t in ROAD_TAGS}
    return tags


def _on_ring(m: LaneletMap, ll, max_lanelets: int = 16, max_length: float = 400.0) -> bool:
    """Whether the lanelet lies on a roundabout's ring: following successors leads back to it
    within ``max_lanelets`` lanelets and ``max_length`` metres, turning one full circle on the
    way (a map without a roundabout element still draws its ring as such a loop)."""
    if ll.id in m._rings:
        return m._rings[ll.id]
    graph, zero = m.graph, (0.0, 0.0)

    def turn_and_length(lanelet):
        c = _xy(lanelet.centerline, zero)
        h = np.unwrap(np.arctan2(*np.diff(c, axis=0)[:, ::-1].T)) if len(c) > 1 else np.zeros(1)
        return float(h[-1] - h[0]), float(_arc(c)[-1]), float(h[0]), float(h[-1])

    start = turn_and_length(ll)
    # (lanelet, heading turned before it, length before it, depth)
    stack = [(nxt, start[0] + float(wrap_angle(turn_and_length(nxt)[2] - start[3])), start[1], 1)
             for nxt in graph.following(ll)]
    found = False
    while stack and not found:
        here, turned, length, depth = stack.pop()
        t, n, _, h1 = turn_and_length(here)
        if here.id == ll.id:
            found = abs(abs(turned) - 2 * math.pi) < math.radians(60.0)
            continue
        turned, length = turned + t, length + n
        if depth >= max_lanelets or length > max_length:
            continue
        for nxt in graph.following(here):
            stack.append((nxt, turned + float(wrap_angle(turn_and_length(nxt)[2] - h1)), length, depth + 1))
    m._rings[ll.id] = found
    return found


def _checked(ll, key: str, lo: float, hi: float, source: str) -> float | None:
    """One of our lanelet attributes as a number in (lo, hi] (lo exclusive for speeds and corridors,
    inclusive for the bank), None where absent; out of range or not a number: a MapError."""
    if key not in ll.attributes:
        return None
    v = _float(_attr(ll, key))
    inside = v is not None and (lo <= v <= hi if key.endswith("bank_deg") else lo < v <= hi)
    if not inside:
        raise MapError(f"map {source}: lanelet {ll.id}: {key} must be a number in ({lo:g}, {hi:g}], "
                       f"got {_attr(ll, key)!r}")
    return v


def _has_light(ll) -> bool:
    return any(_attr(reg, "subtype") == "traffic_light" for reg in ll.regulatoryElements)


def route_hdmap(m: LaneletMap, lanelets: list) -> tuple[HDMap, list[str]]:
    """Our HD map along the route lanelets (in order), and notes on what was decided."""
    from scipy.spatial import cKDTree

    notes: list[str] = []
    pieces = [_centre_line(m, ll) for ll in lanelets]
    joined, lengths = [pieces[0]], [float(_arc(pieces[0])[-1])]
    for p in pieces[1:]:
        joined.append(p[1:] if math.hypot(*(p[0] - joined[-1][-1])) < 1e-3 else p)
        lengths.append(float(_arc(p)[-1]))
    points = np.concatenate(joined)
    points = points[np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 1e-6])]
    joints = np.cumsum(lengths)[:-1].tolist()  # arc length of each lanelet joint
    given = all(ll.id in m.centred for ll in lanelets)
    # a centre line the file gives is kept vertex for vertex (a vertex at least every metre); one from the
    # bounds is resampled every metre and smoothed below (drawn bounds wiggle between close vertices)
    points = _densify(points, DENSIFY) if given else _resample_linear(points, DENSIFY)
    points, n_smoothed = _smooth_kinks(points, joints, lengths)
    if n_smoothed:
        notes.append(f"{n_smoothed} kinked lanelet joints smoothed (cubic curves over {KINK_HALF:g} m each side)")
    if not given:
        from scipy.interpolate import make_smoothing_spline

        u = _arc(points)
        smooth = np.column_stack([make_smoothing_spline(u, points[:, k], lam=SMOOTHING)(u) for k in (0, 1)])
        moved = float(np.max(np.hypot(*(smooth - points).T)))
        points = smooth
        notes.append(f"centre line from the lanelets' bounds, smoothed (moved by at most {moved:.2f} m)")
    route = _resample(points)
    n = len(route.s)

    # the station range of each route lanelet: its first centre line point projected on the route
    starts = [0]
    est = 0.0
    for k in range(1, len(lanelets)):
        est += lengths[k - 1]
        lo, hi = int((est - 15.0) / SAMPLE_SPACING), int((est + 15.0) / SAMPLE_SPACING) + 1
        starts.append(int(_nearest(route, max(lo, starts[-1]), max(hi, starts[-1] + 1), pieces[k][:1])[0]))
    bounds = [*starts, n]

    tags = {t: np.zeros(n, dtype=bool) for t in ROAD_TAGS}
    speed = np.full(n, np.nan)
    explicit_speed = np.zeros(n, dtype=bool)
    bank = np.zeros(n)
    corridor_left, corridor_right, lane_width = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    per_lanelet_lines = []
    rules = m.rules
    for k, ll in enumerate(lanelets):
        a, b = bounds[k], bounds[k + 1]
        if b <= a:
            continue
        prev_light = k > 0 and _has_light(lanelets[k - 1])
        for t in _lanelet_tags(m, ll, prev_light):
            tags[t][a:b] = True
        planned = _checked(ll, "hybridtrack:speed_kmh", 0.0, 160.0, m.source)
        if planned is not None:
            speed[a:b], explicit_speed[a:b] = kmh_to_mps(planned), True
        else:
            speed[a:b] = rules.speedLimit(ll).speedLimitMPS
        bank[a:b] = math.radians(_checked(ll, "hybridtrack:bank_deg", -20.0, 20.0, m.source) or 0.0)
        lines, corridor = _lines_at(m, ll)
        per_lanelet_lines.append((k, a, b, lines))
        idx = np.arange(a, b)
        pts = route.xy[a:b]
        dist = {}
        for key in {0, 1, corridor["left"], corridor["right"]}:
            dist[key] = cKDTree(_densify(lines[key].points, SAMPLE_SPACING)).query(pts)[0]
        corridor_left[idx] = dist[corridor["left"]] + SHOULDER * lines[corridor["left"]].open_edge
        corridor_right[idx] = dist[corridor["right"]] + SHOULDER * lines[corridor["right"]].open_edge
        lane_width[idx] = dist[0] + dist[1]
        for key, name in (("hybridtrack:corridor_left", corridor_left), ("hybridtrack:corridor_right", corridor_right)):
            v = _checked(ll, key, 0.0, 50.0, m.source)
            if v is not None:
                name[idx] = v
    # curves: no faster than the lateral-acceleration cap (maps written by `maps export` plan their own speed),
    # from CAP_AHEAD metres before the curve (the speed controller follows its target with a lag)
    # and no faster than a car steers from one curvature to the next (S-bends of a few metres in junctions)
    back, ahead = int(2.0 / SAMPLE_SPACING), int(CAP_AHEAD / SAMPLE_SPACING)

    def most_ahead(values):
        padded = np.pad(values, (back, ahead), mode="edge")
        return np.max(np.lib.stride_tricks.sliding_window_view(padded, back + ahead + 1), axis=1)

    kappa_rate = np.abs(np.gradient(route.kappa, SAMPLE_SPACING))
    cap = np.minimum(np.sqrt(A_LAT_CAP / np.maximum(most_ahead(np.abs(route.kappa)), 1e-9)),
                     KAPPA_RATE_CAP / np.maximum(most_ahead(kappa_rate), 1e-9))
    speed = np.where(explicit_speed, speed, np.minimum(speed, np.maximum(cap, MIN_CAP)))
    boundaries = _chain(route, per_lanelet_lines)
    hdmap = HDMap(route=route, boundaries=boundaries, corridor_left=corridor_left, corridor_right=corridor_right,
                  lane_width=lane_width, tags=tags, speed_limit=speed, utm_zone=m.utm_zone, bank=bank)
    return hdmap, notes


def _chain(route: Polyline, per_lanelet: list) -> list[Boundary]:
    """One Boundary per line that runs on from lanelet to lanelet, every SAMPLE_SPACING metres,
    each vertex with its station (nearest route sample near its lanelet) and marking."""
    out: list[Boundary] = []
    open_: dict[int, list] = {}  # line index -> [(points, marking, kind, a, b)]

    def close(key):
        parts = open_.pop(key)
        pts, marks, kinds, idx = [], [], [], []
        for points, marking, kind, a, b in parts:
            d = _densify(points, SAMPLE_SPACING)
            if pts and math.hypot(*(d[0] - pts[-1][-1])) < 1e-6:  # the shared vertex is the next lanelet's
                pts[-1], idx[-1], marks[-1] = pts[-1][:-1], idx[-1][:-1], marks[-1][:-1]  # (zones hold from the start)
            pts.append(d)
            idx.append(_nearest(route, a - 50, b + 50, d))
            marks.append(np.full(len(d), MARKING_CODES[marking], dtype=np.uint8))
            kinds += [kind] * len(d)
        p, i = np.concatenate(pts), np.concatenate(idx)
        if len(p) < 2:
            return
        # one vertex per route sample the line runs beside (as a scenario file's lines): the line read
        # as a function of the station of its points
        c, sn = np.cos(route.yaw[i]), np.sin(route.yaw[i])
        along = route.s[i] + c * (p[:, 0] - route.x[i]) + sn * (p[:, 1] - route.y[i])
        keep = np.concatenate([[True], np.diff(np.maximum.accumulate(along)) > 1e-9])
        along, p, code = along[keep], p[keep], np.concatenate(marks)[keep]
        j = np.arange(int(math.ceil(along[0] / SAMPLE_SPACING - 1e-4)), int(along[-1] / SAMPLE_SPACING + 1e-4) + 1)
        j = j[(j >= 0) & (j < len(route.s))]
        if len(j) < 2:
            return
        at = route.s[j]
        p = np.column_stack([np.interp(at, along, p[:, 0]), np.interp(at, along, p[:, 1])])
        code = code[np.clip(np.searchsorted(along, at), 0, len(code) - 1)]
        i = j
        lateral = _lateral(route, i, p)
        kind = max(set(kinds), key=kinds.count)
        offset = float(np.median(lateral))
        role = {"center": "center", "lane": "lane"}.get(kind, "curb_left" if offset > 0 else "curb_right")
        side = 1 if key == 1 else -1 if key == 0 else 0
        out.append(Boundary(points=p, s=route.s[i], marking=code, kind=kind, offset=offset,
                            role=role, side=side))

    for _, a, b, lines in per_lanelet:
        for key in list(open_):
            line = lines.get(key)
            last = open_[key][-1][0]
            if line is None or math.hypot(*(line.points[0] - last[-1])) > JOIN_GAP:
                close(key)
        for key, line in lines.items():
            open_.setdefault(key, []).append((line.points, line.marking, line.kind, a, b))
    for key in list(open_):
        close(key)
    out.sort(key=lambda bd: bd.offset)
    return out



# --- export ---

def _line_attributes(kind: str, marking: str) -> dict[str, str]:
    if marking == "none":
        return {"type": "road_border"} if kind == "curb" else {"type": "virtual"}
    attrs = {"type": "line_thin", "subtype": "solid" if marking == "solid" else "dashed"}
    if marking == "faint":
        attrs["hybridtrack:marking"] = "faint"
    return attrs


def export_osm(scenario, path: str | Path) -> tuple[int, int]:
    """Write the scenario's HD map as a Lanelet2 OSM file (``export_hdmap``); returns the ids of
    the route's first and last lanelets (the route to ask for when loading it back)."""
    return export_hdmap(scenario.hdmap, f"scenario {scenario.name}", path)


def export_hdmap(hd: HDMap, name: str, path: str | Path) -> tuple[int, int]:
    """Write an HD map as a Lanelet2 OSM file; returns the ids of the route's first and last
    lanelets (the route to ask for when loading it back). ``name`` says what the map is in errors.

    Every line across the road becomes a line string (cut where anything along the road changes,
    and at least every EXPORT_MAX_LANELET metres), every lane between two lines a lanelet (those
    beyond the centre line run the other way). The ego lanelets carry the route as their centre
    line, their speed (``hybridtrack:speed_kmh``, exact; ``speed_limit`` for other tools), tags
    (``hybridtrack:tags``; ``turn_direction`` in an intersection), bank and corridor; a faint
    line is a dashed one with ``hybridtrack:marking=faint``. GNSS zones and the start are not map
    content: a scenario file with ``map:`` carries them. Lines at a constant offset from the route
    (every scenario file's, and a lane drawn from a track: ``maps.from_track``) are written exactly;
    a loaded map's own lines are not re-exported.
    """
    l2 = _lanelet2()
    from lanelet2.core import AttributeMap, Lanelet, LineString3d, Point3d, getId
    from lanelet2.io import Origin
    from lanelet2.projection import UtmProjector

    r = hd.route
    n = len(r.s)
    lat0, lon0 = utm_to_wgs84(float(r.x[0]), float(r.y[0]), hd.utm_zone)
    if utm_zone_of(lon0) != hd.utm_zone:
        raise MapError(f"{name}: its UTM zone {hd.utm_zone} is not the zone of its origin "
                       f"({utm_zone_of(lon0)}); Lanelet2's projector would place it elsewhere")
    e0, n0 = wgs84_to_utm(lat0, lon0, hd.utm_zone)
    # per route sample: the lines across the road (offset, kind, marking code) and everything else that cuts
    marks = []
    for b in hd.boundaries:
        idx = np.clip(np.rint(b.s / SAMPLE_SPACING).astype(int), 0, n - 1)
        marks.append((b, idx))
    signature = []
    tag_names = [t for t in ROAD_TAGS if t != "normal"]
    for j in range(n):
        lines = []
        for b, idx in marks:
            k = np.searchsorted(idx, j)
            if k < len(idx) and idx[k] == j and (k < len(idx) - 1 or j == n - 1):  # a run's extra sample: the next
                lines.append((round(float(b.offset), 6), b.kind, int(b.marking[k])))
        signature.append((tuple(sorted(set(lines))), tuple(bool(hd.tags[t][j]) for t in tag_names),
                          float(hd.speed_limit[j]), float(hd.bank[j]), float(hd.corridor_left[j]),
                          float(hd.corridor_right[j])))
    cuts = [0]
    max_run = int(EXPORT_MAX_LANELET / SAMPLE_SPACING)
    tolerance = np.array(EXPORT_TOLERANCE)  # speed, bank, corridor left, corridor right

    def differs(a: tuple, b: tuple) -> bool:  # lines and tags exactly; the values within a tolerance
        return a[:2] != b[:2] or bool(np.any(np.abs(np.subtract(a[2:], b[2:])) > tolerance))

    for j in range(1, n - 1):
        if differs(signature[j], signature[cuts[-1]]) or j - cuts[-1] >= max_run:
            cuts.append(j)
    cuts.append(n - 1)
    step = int(round(EXPORT_SPACING / SAMPLE_SPACING))
    points: dict[tuple[float, int], object] = {}

    def point(offset: float, j: int):
        key = (offset, j)
        if key not in points:
            x = float(r.x[j] - offset * math.sin(r.yaw[j])) - e0
            y = float(r.y[j] + offset * math.cos(r.yaw[j])) - n0
            points[key] = Point3d(getId(), x, y, 0.0)
        return points[key]

    lmap = l2.core.LaneletMap()
    first = last = None
    joins: dict[int, object] = {}  # the ego lane's right (0) and left (1) bounds' last points
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        samples = [*range(a, b, step), b]
        lines, tags, _, bank, left, right = signature[a]
        if len({off for off, _, _ in lines}) != len(lines):
            raise MapError(f"{name}: two lines at one offset at s = {r.s[a]:.1f} m")
        offsets = [off for off, _, _ in lines]
        ego = next((k for k in range(len(lines) - 1) if offsets[k] < 0.0 < offsets[k + 1]), None)
        strings = []
        for k, (off, kind, code) in enumerate(lines):
            verts = [point(off, j) for j in samples]
            if ego is not None and k in (ego, ego + 1) and joins.get(k - ego) is not None:
                verts[0] = joins[k - ego]  # the ego lane's bounds go on from where the last ones ended (a 1 m taper)
            strings.append(LineString3d(getId(), verts, AttributeMap(_line_attributes(kind, MARKING_NAMES[code]))))
        if ego is not None:
            joins = {0: strings[ego][len(samples) - 1], 1: strings[ego + 1][len(samples) - 1]}
        centre = next((k for k, (_, kind, _) in enumerate(lines) if kind == "center"), len(lines) - 1)
        for k in range(len(lines) - 1):
            lo, hi = offsets[k], offsets[k + 1]
            attrs = {"type": "lanelet", "subtype": "road", "location": "urban", "one_way": "yes"}
            if k < centre:  # our direction: right bound below, left bound above
                ll = Lanelet(getId(), strings[k + 1], strings[k], AttributeMap(attrs))
            else:
                ll = Lanelet(getId(), strings[k].invert(), strings[k + 1].invert(), AttributeMap(attrs))
            if lo < 0.0 < hi:  # the ego lane: the route is its centre line
                kmh = float(hd.speed_limit[a]) * 3.6
                ll.attributes["speed_limit"] = f"{kmh:.1f} km/h"
                ll.attributes["hybridtrack:speed_kmh"] = repr(kmh)
                ll.attributes["hybridtrack:corridor_left"] = repr(left)
                ll.attributes["hybridtrack:corridor_right"] = repr(right)
                on = [t for t, flag in zip(tag_names, tags, strict=True) if flag]
                if on:
                    ll.attributes["hybridtrack:tags"] = ",".join(on)
                if "intersection" in on:
                    ll.attributes["turn_direction"] = "straight"
                if bank:
                    ll.attributes["hybridtrack:bank_deg"] = repr(math.degrees(bank))
                ll.centerline = LineString3d(getId(), [point(0.0, j) for j in samples])
                first = ll.id if first is None else first
                last = ll.id
            lmap.add(ll)
    if first is None:
        raise MapError(f"{name}: no lane contains the route")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    l2.io.write(str(path), lmap, UtmProjector(Origin(lat0, lon0)))
    return first, last


__all__ = ["A_LAT_CAP", "LaneletMap", "export_hdmap", "export_osm", "load_lanelet_map", "route_hdmap"]

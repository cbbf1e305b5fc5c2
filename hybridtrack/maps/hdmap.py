"""The HD map: the route (ideal path), lane boundaries with markings, road tags, corridor, speed.

The model is lanelet-shaped so that a Lanelet2 map can be loaded into it: the route is the
centre line of the driven lanelet sequence, each ``Boundary`` is a lanelet line string with its
marking (Lanelet2 ``type``/``subtype``: solid, dashed, none), tags are the lanelets' ``subtype``
(intersection, roundabout, tunnel ...) by station, and the corridor is bounded by the centre line
(or left road border) and the right road border. Everything is indexed by station ``s`` along the
route, sampled every ``SAMPLE_SPACING`` metres, so every query is an index lookup.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from hybridtrack.errors import PathError
from hybridtrack.geo import DEFAULT_UTM_ZONE
from hybridtrack.jit import jit
from hybridtrack.maps.geometry import SAMPLE_SPACING, Polyline

MARKING_CODES = {"none": 0, "solid": 1, "dashed": 2, "faint": 3}
MARKING_NAMES = {v: k for k, v in MARKING_CODES.items()}
ROAD_TAGS = ("normal", "junction", "roundabout", "intersection", "tunnel")
COMPLEX_TAGS = ("roundabout", "intersection")
DASH_LINE, DASH_PERIOD = 3.0, 8.0  # [m] Korean urban dashed line: 3 m paint, 5 m gap
FAINT_LINE, FAINT_PERIOD = 0.8, 6.0  # [m] worn paint: short remnants


@dataclass(frozen=True)
class LaneLayout:
    """Lanes across the road at a station: ``ego`` counts same-direction lanes from the right curb (1)."""

    width: float  # [m]
    same_direction: int = 1
    opposing: int = 1
    ego: int = 1

    def boundaries(self) -> list[tuple[float, str, str]]:
        """(lateral offset from the ego-lane centre [m], kind, role) from right to left.

        kind: curb | lane | center; role: curb_right, lane, center, curb_left. The ego lane's own
        boundaries are those at -width/2 (its right) and +width/2 (its left).
        """
        w = self.width
        right_curb = -(w / 2 + (self.ego - 1) * w)
        out = []
        for k in range(self.same_direction + 1):
            off = right_curb + k * w
            if k == 0:
                kind, role = "curb", "curb_right"
            elif k == self.same_direction:
                kind, role = ("center", "center") if self.opposing > 0 else ("curb", "curb_left")
            else:
                kind, role = "lane", "lane"
            out.append((off, kind, role))
        for k in range(1, self.opposing + 1):
            off = right_curb + (self.same_direction + k) * w
            kind, role = ("curb", "curb_left") if k == self.opposing else ("lane", "lane")
            out.append((off, kind, role))
        return out

    @property
    def corridor(self) -> tuple[float, float]:
        """(left, right) margins [m] from the ego-lane centre: the centre line (or left curb) and the curb."""
        w = self.width
        right = w / 2 + (self.ego - 1) * w
        left = w / 2 + (self.same_direction - self.ego) * w
        return left, right


@dataclass
class Boundary:
    """A painted (or unpainted) line along the route: a lanelet line string."""

    points: np.ndarray  # (N, 2) [m] UTM
    s: np.ndarray  # (N,) [m] route station of each vertex
    marking: np.ndarray  # (N,) uint8, MARKING_CODES
    kind: str  # curb | lane | center
    offset: float  # [m] lateral offset from the route (a map's lines: the median of their vertices')
    role: str = "lane"
    side: int = 0  # +1 the ego lane's left line, -1 its right line, 0 another line

    def painted(self) -> np.ndarray:
        """Per vertex: is paint there (dash pattern and faint wear applied)?"""
        m = self.marking
        phase = np.mod(self.s, DASH_PERIOD)
        faint = np.mod(self.s, FAINT_PERIOD) < FAINT_LINE
        return (m == 1) | ((m == 2) & (phase < DASH_LINE)) | ((m == 3) & faint)


class Projection(NamedTuple):  # a tuple: made every cycle, several times faster than a frozen dataclass
    s: float  # [m] station of the nearest route point
    lateral: float  # [m] signed offset of the point from the route (+ = left)
    index: int  # route sample index
    yaw: float  # [rad] route yaw there


@dataclass(frozen=True)
class RoadInfo:
    """What the observer reads from the map: the complex flag of SPEC section 4 and why."""

    complex: bool
    tags_ahead: tuple[str, ...]
    min_radius_ahead: float  # [m], inf on straights


@dataclass
class HDMap:
    route: Polyline
    boundaries: list[Boundary]
    corridor_left: np.ndarray  # (N,) [m] margin from the route to the left limit
    corridor_right: np.ndarray  # (N,) [m] margin from the route to the right limit (positive)
    lane_width: np.ndarray  # (N,) [m] width of the ego lane
    tags: dict[str, np.ndarray]  # tag -> (N,) bool
    speed_limit: np.ndarray  # (N,) [m/s]
    utm_zone: int = DEFAULT_UTM_ZONE  # the UTM zone of x, y (GNSS fixes are projected into it)
    bank: np.ndarray | None = None  # (N,) [rad] road bank angle; None: a flat road
    complex_preview: float = 20.0  # [m] SPEC section 4
    complex_radius: float = 30.0  # [m] R_complex
    _complex: np.ndarray | None = field(default=None, repr=False)
    _waypoints: dict = field(default_factory=dict, repr=False)
    _table: np.ndarray | None = field(default=None, repr=False)
    _next_change: list | None = field(default=None, repr=False)
    derived: dict = field(default_factory=dict, repr=False)  # results others compute once per map, keyed by them

    def __post_init__(self):
        n = len(self.route.s)
        if self.bank is None:
            self.bank = np.zeros(n)
        for name in ("corridor_left", "corridor_right", "lane_width", "speed_limit", "bank"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"HDMap.{name} must have one value per route sample ({n})")
        self._complex = self._complex_flags()

    # --- indexing ---
    @property
    def length(self) -> float:
        return self.route.length

    def index(self, s: float) -> int:
        return min(max(round(s / SAMPLE_SPACING), 0), len(self.route.s) - 1)

    def indices(self, s: np.ndarray) -> np.ndarray:
        """``index`` of every station of an array (the same rounding: half to even)."""
        return np.clip(np.rint(np.asarray(s) / SAMPLE_SPACING), 0, len(self.route.s) - 1).astype(np.int64)

    def pose_at(self, s: float, lateral: float = 0.0) -> tuple[float, float, float]:
        """(x, y, yaw) of the point ``lateral`` metres left of the route at station ``s`` (the
        route sample nearest to it), with the route's yaw there."""
        r, i = self.route, self.index(s)
        return (float(r.x[i] - lateral * math.sin(r.yaw[i])), float(r.y[i] + lateral * math.cos(r.yaw[i])),
                float(r.yaw[i]))

    # --- projection onto the route ---
    def project(self, x: float, y: float, s_hint: float | None = None, window: float = 8.0) -> Projection:
        """Nearest route point to (x, y): followed from s_hint with a few steps along the route (the
        common case of a vehicle that moved less than a few metres since the last query), else a
        search of the window around s_hint, or of the whole route without a hint."""
        if self._table is None:  # (N, 6): x, y, cos(yaw), sin(yaw), s, yaw per route sample
            r = self.route
            self._table = np.ascontiguousarray(np.column_stack([r.x, r.y, np.cos(r.yaw), np.sin(r.yaw), r.s, r.yaw]))
        return Projection(*_project(self._table, x, y, -1.0 if s_hint is None else float(s_hint), window,
                                    SAMPLE_SPACING))

    def project_many(self, points: np.ndarray, s_hints: np.ndarray, window: float = 8.0):
        """Vectorised local projection of points (N, 2) near stations s_hints (N,).

        Returns (s, lateral, index) arrays.
        """
        r = self.route
        k = int(window / SAMPLE_SPACING)
        centre = np.rint(np.asarray(s_hints) / SAMPLE_SPACING).astype(int)
        cand = np.minimum(np.maximum(centre[:, None] + np.arange(-k, k + 1)[None, :], 0), len(r.s) - 1)
        d2 = (r.x[cand] - points[:, :1]) ** 2 + (r.y[cand] - points[:, 1:2]) ** 2
        i = cand[np.arange(len(points)), np.argmin(d2, axis=1)]
        dx, dy = points[:, 0] - r.x[i], points[:, 1] - r.y[i]
        c, sn = np.cos(r.yaw[i]), np.sin(r.yaw[i])
        s = np.minimum(np.maximum(r.s[i] + dx * c + dy * sn, 0.0), r.length)
        return s, -dx * sn + dy * c, i

    def corridor_excess(self, x: float, y: float, yaw: float, footprint: np.ndarray, s_hint: float,
                        window: float = 8.0) -> tuple[float, float]:
        """How far [m] the footprint (vehicle-frame corners, (K, 2)) of a rear axle at (x, y, yaw)
        reaches beyond the corridor's left and right limits (> 0: outside), each corner projected
        as ``project_many`` does near ``s_hint``; one compiled call, as it runs every tick."""
        if self._table is None:
            self.project(x, y, s_hint)  # builds the table
        return _corridor_excess(self._table, self.corridor_left, self.corridor_right, x, y, yaw, footprint,
                                float(s_hint), int(window / SAMPLE_SPACING), SAMPLE_SPACING)

    # --- queries of the system ---
    def global_path(self, s: float, n: int = 30, spacing: float = 1.0) -> np.ndarray:
        """The paper's global path: n map points every ``spacing`` m along the route from station s.

        The points are the map's own waypoints (route samples), starting at the one nearest to s,
        so consecutive points are exactly ``spacing`` apart along the route.
        """
        rows, lo = self.waypoints(s, n, spacing)
        return rows[lo : lo + n]

    def waypoints(self, s: float, n: int = 30, spacing: float = 1.0) -> tuple[np.ndarray, int]:
        """``global_path`` as (rows, lo): the path is rows[lo : lo + n], rows the route decimated to
        the spacing (for per-cycle kernels that read the window without a slice being made)."""
        cached = self._waypoints.get(spacing)
        if cached is None:  # the route decimated to the spacing, one contiguous array per phase
            step = max(1, round(spacing / SAMPLE_SPACING))
            xy = self.route.xy
            cached = self._waypoints[spacing] = (step, [np.ascontiguousarray(xy[k::step]) for k in range(step)])
        step, phases = cached
        i0 = self.index(s)
        rows, lo = phases[i0 % step], i0 // step
        if lo + n > len(rows):
            raise PathError(f"no global path: station {s:.1f} m is within {n * spacing:.0f} m of the route's end")
        return rows, lo

    def road_info(self, s: float) -> RoadInfo:
        i = self.index(s)
        j = self.index(s + self.complex_preview)
        tags = tuple(t for t in COMPLEX_TAGS + ("junction", "tunnel") if self.tags[t][i : j + 1].any())
        kmax = float(np.max(np.abs(self.route.kappa[i : j + 1])))
        radius = 1.0 / kmax if kmax > 0 else float("inf")
        return RoadInfo(complex=bool(self._complex[i]), tags_ahead=tags, min_radius_ahead=radius)

    def is_complex(self, s: float) -> bool:
        return bool(self._complex[self.index(s)])

    def distance_to_complex_change(self, s: float, horizon: float) -> float | None:
        """[m] from station s to where the complex flag next changes, if within ``horizon`` m."""
        if self._next_change is None:  # per sample: the station of the next change (a list: read per cycle)
            flag = self._complex
            change = np.flatnonzero(flag[1:] != flag[:-1]) + 1
            nxt = np.searchsorted(change, np.arange(len(flag)), side="right")
            ahead = np.append(change * SAMPLE_SPACING, np.inf)[nxt]
            self._next_change = ahead.tolist()
        d = self._next_change[self.index(s)] - s
        return d if d <= horizon else None

    def corridor_lines(self) -> tuple[np.ndarray, np.ndarray]:
        """The corridor's left and right limits as (N, 2) UTM polylines."""
        return self.route.offset(self.corridor_left), self.route.offset(-self.corridor_right)

    def _complex_flags(self) -> np.ndarray:
        n = len(self.route.s)
        k = int(round(self.complex_preview / SAMPLE_SPACING))
        flag = np.zeros(n, dtype=bool)
        for t in COMPLEX_TAGS:
            flag |= self.tags[t]
        flag |= np.abs(self.route.kappa) > 1.0 / self.complex_radius
        # look ahead: flag[i] = any(flag[i : i + k + 1]) via a reversed running window
        padded = np.concatenate([flag, np.zeros(k, dtype=bool)]).astype(np.int32)
        csum = np.concatenate([[0], np.cumsum(padded)])
        return (csum[np.arange(n) + k + 1] - csum[np.arange(n)]) > 0


@jit
def _project(table, x, y, s_hint, window, spacing):
    """(s, lateral, index, yaw) of the route sample nearest to (x, y); ``s_hint`` < 0: no hint."""
    last = table.shape[0] - 1
    lo, hi = 0, last + 1  # without a hint: the whole route
    if s_hint >= 0.0:
        c = min(max(int(round(s_hint / spacing)), 0), last)
        i, settled = c, False
        for _ in range(4):  # follow the route: a step of the along-track offset at a time
            along = (x - table[i, 0]) * table[i, 2] + (y - table[i, 1]) * table[i, 3]
            j = min(max(i + int(round(along / spacing)), 0), last)
            if j == i:  # settled, unless far from the route: then the window search decides
                settled = abs(-(x - table[i, 0]) * table[i, 3] + (y - table[i, 1]) * table[i, 2]) <= 10.0
                break
            i = j
        k = int(window / spacing)
        lo, hi = (i, i + 1) if settled else (max(0, c - k), min(last + 1, c + k + 1))
    i, best = lo, np.inf
    for q in range(lo, hi):
        d = (table[q, 0] - x) ** 2 + (table[q, 1] - y) ** 2
        if d < best:
            i, best = q, d
    dx, dy = x - table[i, 0], y - table[i, 1]
    along = dx * table[i, 2] + dy * table[i, 3]
    lateral = -dx * table[i, 3] + dy * table[i, 2]
    return min(max(table[i, 4] + along, 0.0), table[last, 4]), lateral, i, table[i, 5]


@jit
def _corridor_excess(table, left, right, x, y, yaw, footprint, s_hint, k, spacing):
    """``corridor_excess``: per corner the nearest route sample within k samples of s_hint (the
    first of equals, as np.argmin), its lateral offset, and the largest excess on either side."""
    last = table.shape[0] - 1
    c, sn = np.cos(yaw), np.sin(yaw)
    centre = int(np.rint(s_hint / spacing))
    worst_left, worst_right = -np.inf, -np.inf
    for j in range(footprint.shape[0]):
        px = x + c * footprint[j, 0] - sn * footprint[j, 1]
        py = y + sn * footprint[j, 0] + c * footprint[j, 1]
        best, i = np.inf, 0
        for q in range(centre - k, centre + k + 1):
            m = min(max(q, 0), last)
            d = (table[m, 0] - px) ** 2 + (table[m, 1] - py) ** 2
            if d < best:
                best, i = d, m
        dx, dy = px - table[i, 0], py - table[i, 1]
        lat = -dx * table[i, 3] + dy * table[i, 2]
        worst_left = max(worst_left, lat - left[i])
        worst_right = max(worst_right, -lat - right[i])
    return worst_left, worst_right

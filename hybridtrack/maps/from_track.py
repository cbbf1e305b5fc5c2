"""A Lanelet2 lane along a recorded drive: teach the path once, track it again.

``lane_from_track`` takes the positions a drive carries (``bags.track.read_track`` reads them from a
ROS 2 bag's ``sensor_msgs/NavSatFix`` or ``nmea_msgs/Sentence`` messages, or a plain NMEA log), projects them
into the UTM zone of the first fix (``geo.wgs84_to_utm``), smooths them into a centre line and
writes a lane of width W around it as Lanelet2 OSM (``maps.lanelet.export_hdmap``, the writer of
``maps export``), which ``maps info``, ``sim --map`` and ``replay --map`` load like any map. The
lane is a chain of lanelets of at most ``EXPORT_MAX_LANELET`` metres, so the map has exactly one
route (``--route`` may be left out).

Times. A fix's time is its measurement time: a NavSatFix's header stamp, an NMEA fix's GGA UTC
time of day (past midnight carried on). A fix without a position (NavSatFix status NO_FIX or a
non-finite latitude, longitude; GGA quality 0) and an NMEA line that does not parse are left out
and counted.

Checks, each a ``TrackError`` naming the file and the fix (its index among the fixes with a
position, its time from the first fix, its latitude and longitude):

- fewer than two fixes with a position;
- a time that does not increase from one fix to the next;
- a gap: more than ``MAX_GAP_S`` (2 s: twenty epochs of a 10 Hz receiver, two of a 1 Hz one)
  between two fixes, a step longer than ``MAX_STEP_M`` (50 m), or one faster than
  ``MAX_SPEED_MPS`` (70 m/s, 252 km/h: a jump, not a car);
- a reversal: the track turns back on itself, its direction turning by more than
  ``REVERSAL_DEG`` (120 deg) from one step to the next (a road's tightest turn, 5 m of radius,
  turns 11 deg a metre).

Before the last check, a fix closer than ``MIN_SPACING_M`` (1 m) to the last one kept is left out
(counted): a standing car's fixes jitter about one point, and the lane needs no vertex closer.

Smoothing. The centre line is a smoothing spline of x and y over the arc length u of the kept
fixes (scipy's ``make_smoothing_spline``), each fix weighted by the track length it stands for
(w_i = (u_{i+1} - u_{i-1}) / 2), so that it minimises::

    sum_i w_i |p_i - c(u_i)|^2 + lam integral |c''(u)|^2 du,     lam = (lambda_c / 2 pi)^4

which is a low-pass filter of the track, 1 / (1 + lam (2 pi / lambda)^4), whatever the fixes'
spacing: a wiggle of wavelength ``lambda_c`` (``cutoff_m``, default CUTOFF_M = 40 m) keeps half
its amplitude, one of 20 m 6 %, one of 100 m 97 %; a curve of 10 m radius turns through 90 deg
in 16 m. The track is continued one cutoff past each end before (``smooth_centre_line``), so
that a drive that ends in a curve keeps its curvature there. What the smoothing moved is
reported: the distance of every fix with a position from the centre line (across it), its
maximum (and where) and RMS. The default cutoff is the one whose map curvature follows the
drive's own best on the comma2k19 example (laika's poses): RMS of map curvature - gyro yaw rate
/ CAN speed (1 s means) 2.7, 1.5, 0.87, 1.1 and 1.5 x 1e-4 /m at cutoffs of 10, 20, 40, 80 and
160 m, the smoothing moving the fixes by at most 2 mm, 5 mm, 1.5, 5.8 and 16 cm (the same
drive's u-blox fixes, noisier: 16, 5.1, 1.6, 1.2 and 1.5 x 1e-4 /m). The curvature of the lane
is that of the spline (exact derivatives), so the map's curvature is the drive's, less the
noise above the cutoff; a step of curvature (a straight running into an arc, no clothoid) is
rounded over about a cutoff (14 cm off the path at the step of a 50 m radius at 40 m).

The lane runs on ``extend_m`` (EXTEND_M = 30 m) past the first and the last fix, as an arc with
the heading and curvature of the centre line's end (``_extended``): a tracker looks
ahead of the car (the paper's path of 30 points about a metre apart), and without the extension
it has no path in the drive's last 30 m. Its left and right boundaries are at +-W/2 along the
normals of the centre line (an error where the centre line turns tighter than W/2), painted
``marking`` (the track does not say; dashed, the common lane line, by default); its corridor
W/2 + ``lanelet.SHOULDER`` on either side (an open edge, as the loader reads one); its speed the
drive's over each lanelet (``hybridtrack:speed_kmh``: the lanelet's length over the time the
drive took along it; one the drive covered for less than 10 m, as the extensions, its
neighbour's; at least MIN_SPEED_KMH, at most 160 km/h), so that ``sim`` drives the taught path
at the taught speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hybridtrack.errors import HybridtrackError

MAX_GAP_S = 2.0  # [s] longest time between two fixes
MAX_STEP_M = 50.0  # [m] longest step between two fixes
MAX_SPEED_MPS = 70.0  # [m/s] fastest step between two fixes
MIN_SPACING_M = 1.0  # [m] a fix closer than this to the last one kept is left out
REVERSAL_DEG = 120.0  # [deg] a turn of the direction from one step to the next beyond this: a reversal
CUTOFF_M = 40.0  # [m] wavelength the smoothing halves (docstring)
EXTEND_M = 30.0  # [m] the lane runs on past the drive's ends: a tracker's look-ahead (the paper's 30 points a metre)
DEFAULT_WIDTH_M = 3.5  # [m] lane width
MIN_SPEED_KMH = 5.0  # [km/h] the lanelets' speed at least
MAX_SPEED_KMH = 160.0  # [km/h] and at most (the map loader's range)
MARKINGS = ("dashed", "solid", "none")
class TrackError(HybridtrackError):
    """A recorded track a lane cannot be drawn along (names the file and where on the track)."""


@dataclass
class Track:
    """The fixes with a position of a recorded drive, in order."""

    source: str  # the file, and the topic of a bag
    t: np.ndarray  # [s] measurement times
    lat: np.ndarray  # [deg]
    lon: np.ndarray  # [deg]
    skipped: dict[str, int] = field(default_factory=dict)  # why -> fixes or lines left out


@dataclass
class TrackLane:
    """A lane drawn along a track, and what drawing it did."""

    hdmap: object  # maps.hdmap.HDMap
    fixes: int  # fixes with a position read
    kept: int  # fixes the centre line was smoothed through
    skipped: dict[str, int]
    moved_max_m: float  # [m] the smoothing's largest displacement of a fix: its distance from the centre line
    moved_max_at_m: float  # [m] station of that fix
    moved_rms_m: float  # [m] RMS over every fix with a position
    cutoff_m: float
    width_m: float
    duration_s: float
    max_curvature: float  # [1/m] of the centre line
    extend_m: float  # [m] the lane runs on this far past the first and the last fix
    first_fix_s: float  # [m] the station of the first fix kept
    last_fix_s: float  # [m] and of the last


def _where(track: Track, k: int) -> str:
    return (f"fix {k} (t = {track.t[k] - track.t[0]:.2f} s from the first, at {track.lat[k]:.7f}, "
            f"{track.lon[k]:.7f})")


# --- checking ---

def check_track(track: Track, zone: int) -> tuple[np.ndarray, np.ndarray]:
    """The track's fixes in UTM (N, 2) and the indices of those kept (module docstring's checks)."""
    from hybridtrack.geo import wgs84_to_utm

    n = len(track.t)
    if n < 2:
        raise TrackError(f"{track.source}: {n} fix{'es' if n != 1 else ''} with a position; a lane needs at least two")
    dt = np.diff(track.t)
    back = np.flatnonzero(dt <= 0.0)
    if len(back):
        k = int(back[0]) + 1
        raise TrackError(f"{track.source}: the time does not increase at {_where(track, k)} "
                         f"({dt[k - 1]:+.3f} s from the fix before)")
    x, y = wgs84_to_utm(track.lat, track.lon, zone)
    xy = np.column_stack([x, y])
    step = np.hypot(*np.diff(xy, axis=0).T)
    for k in range(1, n):
        if dt[k - 1] > MAX_GAP_S:
            raise TrackError(f"{track.source}: a gap of {dt[k - 1]:.2f} s without a fix before {_where(track, k)} "
                             f"(at most {MAX_GAP_S:g} s)")
        if step[k - 1] > MAX_STEP_M:
            raise TrackError(f"{track.source}: a gap of {step[k - 1]:.1f} m from the fix before to {_where(track, k)} "
                             f"(at most {MAX_STEP_M:g} m)")
        if step[k - 1] / dt[k - 1] > MAX_SPEED_MPS:
            raise TrackError(f"{track.source}: a jump of {step[k - 1]:.1f} m in {dt[k - 1]:.3f} s to "
                             f"{_where(track, k)} (faster than {MAX_SPEED_MPS:g} m/s)")
    kept = [0]
    for k in range(1, n):
        if math.hypot(*(xy[k] - xy[kept[-1]])) >= MIN_SPACING_M:
            kept.append(k)
    kept = np.array(kept)
    if len(kept) < 2:
        raise TrackError(f"{track.source}: the track does not leave a circle of {MIN_SPACING_M:g} m around its "
                         f"first fix ({n} fixes)")
    d = np.diff(xy[kept], axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs(np.angle(np.exp(1j * np.diff(heading))))
    rev = np.flatnonzero(turn > math.radians(REVERSAL_DEG))
    if len(rev):
        k = int(kept[rev[0] + 1])
        raise TrackError(f"{track.source}: the track turns back on itself at {_where(track, k)}: its direction turns "
                         f"by {math.degrees(turn[rev[0]]):.0f} deg from one step to the next (a reversal: at most "
                         f"{REVERSAL_DEG:g} deg)")
    return xy, kept


# --- the lane ---

def _weights(u: np.ndarray) -> np.ndarray:
    w = np.empty_like(u)
    w[1:-1] = 0.5 * (u[2:] - u[:-2])
    w[0], w[-1] = 0.5 * (u[1] - u[0]), 0.5 * (u[-1] - u[-2])
    return w


def _padding(u: np.ndarray, points: np.ndarray, cutoff_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Points continuing the track for a cutoff beyond each end (their arc lengths, their
    positions): a quadratic in u fitted to each coordinate over the last cutoff of the track (or
    half of it, if shorter), so that the curve's heading and curvature run on past its ends."""
    step = float(np.median(np.diff(u)))
    span = min(cutoff_m, 0.5 * float(u[-1]))
    out_u, out_p = [], []
    for end in (0, 1):
        near = u <= span if end == 0 else u >= u[-1] - span
        degree = min(2, int(near.sum()) - 1)
        ahead = np.arange(1, int(math.ceil(cutoff_m / step)) + 1) * step
        where = -ahead[::-1] if end == 0 else u[-1] + ahead
        fits = [np.polynomial.Polynomial.fit(u[near], points[near, k], degree) for k in (0, 1)]
        out_u.append(where)
        out_p.append(np.column_stack([f(where) for f in fits]))
    return np.concatenate([out_u[0], u, out_u[1]]), np.concatenate([out_p[0], points, out_p[1]])


def smooth_centre_line(points: np.ndarray, cutoff_m: float):
    """The smoothing splines (x(u), y(u)) of the points over their arc length u (module docstring),
    and u. The penalty pulls a smoothing spline's curvature to zero at its ends (a natural spline),
    which would straighten the last cutoff of a track that ends in a curve (by 0.8 m at the end of
    a 50 m radius at a cutoff of 40 m): the track is padded past each end (``_padding``) by a
    cutoff, and the spline used between its ends only."""
    from scipy.interpolate import make_interp_spline, make_smoothing_spline

    u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    if len(u) < 5:  # too few for a smoothing spline: the polyline itself
        return [make_interp_spline(u, points[:, k], k=1) for k in (0, 1)], u
    lam = (cutoff_m / (2.0 * math.pi)) ** 4
    uu, pp = _padding(u, points, cutoff_m)
    w = _weights(uu)
    return [make_smoothing_spline(uu, pp[:, k], w=w, lam=lam) for k in (0, 1)], u


def _sampled(splines, u_end: float):
    """The splines' curve from parameter 0 to ``u_end`` sampled every SAMPLE_SPACING metres of its
    own arc length: a Polyline, and the curve's station at each parameter value of a fine grid
    (u_fine, s_fine)."""
    from hybridtrack.maps.geometry import SAMPLE_SPACING, Polyline

    sx, sy = splines
    fine = np.linspace(0.0, u_end, max(int(u_end / 0.02), 2) + 1)
    length = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(sx(fine)), np.diff(sy(fine))))])
    total = float(length[-1])
    s = np.arange(int(math.floor(total / SAMPLE_SPACING + 1e-9)) + 1) * SAMPLE_SPACING
    s = np.append(s, total) if total - s[-1] > 1e-6 else s
    uu = np.interp(s, length, fine)
    dx, dy = sx(uu, 1), sy(uu, 1)
    ddx = sx(uu, 2) if sx.k >= 2 else np.zeros_like(dx)
    ddy = sy(uu, 2) if sy.k >= 2 else np.zeros_like(dy)
    kappa = (dx * ddy - dy * ddx) / np.maximum(np.hypot(dx, dy), 1e-9) ** 3
    route = Polyline(s=s, x=sx(uu), y=sy(uu), yaw=np.arctan2(dy, dx), kappa=kappa)
    return route, fine, length


def _extended(route, extend_m: float):
    """The route run on ``extend_m`` past each end, as an arc with the heading and curvature of
    its end (the mean curvature of its last 5 m), sampled as the route."""
    from hybridtrack.maps.geometry import SAMPLE_SPACING, Polyline

    n = int(round(extend_m / SAMPLE_SPACING))
    if n == 0:
        return route
    ds = np.arange(1, n + 1) * SAMPLE_SPACING
    k5 = max(int(5.0 / SAMPLE_SPACING), 1)
    pieces = []
    for sign, j, kappa in ((-1.0, 0, float(np.mean(route.kappa[:k5]))), (1.0, -1, float(np.mean(route.kappa[-k5:])))):
        yaw = route.yaw[j] + sign * kappa * ds  # heading along the arc, in the route's direction
        mid = route.yaw[j] + sign * kappa * (ds - 0.5 * SAMPLE_SPACING)
        x = route.x[j] + sign * np.cumsum(np.cos(mid)) * SAMPLE_SPACING
        y = route.y[j] + sign * np.cumsum(np.sin(mid)) * SAMPLE_SPACING
        pieces.append((x, y, yaw, np.full(n, kappa)))
    (xb, yb, hb, kb), (xa, ya, ha, ka) = pieces
    cat = [np.concatenate([b[::-1], r, a]) for b, r, a in ((xb, route.x, xa), (yb, route.y, ya), (hb, route.yaw, ha),
                                                          (kb, route.kappa, ka))]
    s = np.concatenate([route.s[0] - ds[::-1], route.s, route.s[-1] + ds]) + extend_m
    return Polyline(s=s - s[0], x=cat[0], y=cat[1], yaw=np.angle(np.exp(1j * cat[2])), kappa=cat[3])


def _offsets(route, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each point's distance from the centre line (across it, at its nearest sample) and that
    sample's station."""
    from scipy.spatial import cKDTree

    k = cKDTree(route.xy).query(xy)[1]
    dx, dy = xy[:, 0] - route.x[k], xy[:, 1] - route.y[k]
    return np.abs(-np.sin(route.yaw[k]) * dx + np.cos(route.yaw[k]) * dy), route.s[k]


def lane_from_track(track: Track, width_m: float = DEFAULT_WIDTH_M, cutoff_m: float = CUTOFF_M,
                    marking: str = "dashed", extend_m: float = EXTEND_M) -> TrackLane:
    """The lane along the track as our HD map (module docstring), and what drawing it did."""
    from hybridtrack.geo import utm_zone_of
    from hybridtrack.maps.geometry import SAMPLE_SPACING
    from hybridtrack.maps.hdmap import MARKING_CODES, ROAD_TAGS, Boundary, HDMap
    from hybridtrack.maps.lanelet import EXPORT_MAX_LANELET, SHOULDER

    if not (math.isfinite(width_m) and 1.0 <= width_m <= 10.0):
        raise TrackError(f"--width must be a lane width in [1, 10] m, got {width_m}")
    if not (math.isfinite(cutoff_m) and cutoff_m > 0.0):
        raise TrackError(f"--smoothing must be a wavelength > 0 m, got {cutoff_m}")
    if not (math.isfinite(extend_m) and 0.0 <= extend_m <= 200.0):
        raise TrackError(f"--extend must be a length in [0, 200] m, got {extend_m}")
    if marking not in MARKINGS:
        raise TrackError(f"--marking must be one of {', '.join(MARKINGS)}, got {marking!r}")
    if len(track.lat) and track.lat[0] < 0.0:
        raise TrackError(f"{track.source}: southern-hemisphere tracks are not supported (nor are such maps)")
    zone = utm_zone_of(float(track.lon[0])) if len(track.lon) else 0
    xy, kept = check_track(track, zone)
    skipped = dict(track.skipped)
    if len(kept) < len(xy):
        why = f"fixes within {MIN_SPACING_M:g} m of the last one kept (no closer vertex needed)"
        skipped[why] = len(xy) - len(kept)
    points = xy[kept]
    splines, u = smooth_centre_line(points, cutoff_m)
    route, fine, length = _sampled(splines, float(u[-1]))
    if route.length < 2.0 * SAMPLE_SPACING:
        raise TrackError(f"{track.source}: the track is {route.length:.2f} m long: too short for a lane")
    route = _extended(route, extend_m)
    station = np.interp(u, fine, length) + route.s[int(round(extend_m / SAMPLE_SPACING))]  # each kept fix's
    moved, moved_at = _offsets(route, xy)
    k_max = int(np.argmax(np.abs(route.kappa)))
    if abs(route.kappa[k_max]) * width_m / 2.0 >= 1.0:
        raise TrackError(f"{track.source}: the smoothed track turns with a radius of "
                         f"{1.0 / abs(route.kappa[k_max]):.2f} m at s = {route.s[k_max]:.1f} m, tighter than half "
                         f"the lane ({width_m / 2:g} m)")
    n = len(route.s)
    # the speed the drive went over each lanelet's stretch (EXPORT_MAX_LANELET metres), stepwise along the route;
    # a stretch the drive covered for less than 10 m (the extensions) takes its neighbour's
    t_kept = track.t[kept]
    edges = np.clip(np.append(np.arange(0.0, route.length, EXPORT_MAX_LANELET), route.length), station[0],
                    station[-1])
    times = np.interp(edges, station, t_kept)
    covered = np.diff(edges) > 10.0
    if covered.any():
        kmh = 3.6 * np.diff(edges)[covered] / np.maximum(np.diff(times)[covered], 1e-9)
        kmh = np.interp(np.arange(len(covered)), np.flatnonzero(covered), kmh)  # (beyond: the nearest)
    else:  # a drive of 20 m at most: its mean speed
        kmh = np.full(len(covered), 3.6 * (station[-1] - station[0]) / max(float(t_kept[-1] - t_kept[0]), 1e-9))
    kmh = np.clip(kmh, MIN_SPEED_KMH, MAX_SPEED_KMH)
    piece = np.minimum((route.s / EXPORT_MAX_LANELET).astype(int), len(kmh) - 1)
    speed = kmh[piece] / 3.6
    half = width_m / 2.0
    code = MARKING_CODES[marking]
    boundaries = []
    for side, role in ((-1, "curb_right"), (1, "curb_left")):
        off = side * half
        pts = np.column_stack([route.x - off * np.sin(route.yaw), route.y + off * np.cos(route.yaw)])
        boundaries.append(Boundary(points=pts, s=route.s.copy(), marking=np.full(n, code, dtype=np.uint8),
                                   kind="lane", offset=off, role=role, side=side))
    tags = {t: np.zeros(n, dtype=bool) for t in ROAD_TAGS}
    hd = HDMap(route=route, boundaries=boundaries, corridor_left=np.full(n, half + SHOULDER),
               corridor_right=np.full(n, half + SHOULDER), lane_width=np.full(n, width_m), tags=tags,
               speed_limit=speed, utm_zone=zone, bank=np.zeros(n))
    k = int(np.argmax(moved))
    return TrackLane(hdmap=hd, fixes=len(track.t), kept=len(kept), skipped=skipped,
                     moved_max_m=float(moved[k]), moved_max_at_m=float(moved_at[k]),
                     moved_rms_m=float(np.sqrt(np.mean(moved**2))), cutoff_m=cutoff_m, width_m=width_m,
                     duration_s=float(track.t[-1] - track.t[0]), max_curvature=float(abs(route.kappa[k_max])),
                     extend_m=extend_m, first_fix_s=float(station[0]), last_fix_s=float(station[-1]))


__all__ = ["CUTOFF_M", "DEFAULT_WIDTH_M", "MARKINGS", "Track", "TrackError", "TrackLane", "check_track",
           "lane_from_track", "smooth_centre_line"]

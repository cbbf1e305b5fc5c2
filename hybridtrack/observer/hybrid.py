"""The hybrid trackers (paper section III-E, Table 3).

All three trackers run every cycle (each at its own rate: the GPS ones hold their last command
between their cycles); the observer hands control to one:

| GPS reliability | HD-map road info (complex) | lane reliability | tracker |
|---|---|---|---|
| 0 | * | * | pp-vision |
| 1 | 1 | * | stanley-gps |
| 1 | 0 | 1 | pp-vision |
| 1 | 0 | 0 | pp-gps |

GPS unreliable and no vision path: no command, the named degraded state (hold, then a
minimal-risk stop) takes over in the simulator.

- ``hybrid-paper``: Table 3 exactly, instant switch.
- ``hybrid``: the same table, with a minimum dwell time against chattering, and a bumpless
  handover: the incoming tracker's filter starts from the current steering and its command is
  blended in over ``blend_time``. Beyond that: a hand-over the map announces (the complex flag
  changes ahead) is blended in over the ``anticipate`` seconds before the station of the change,
  so the incoming tracker is fully in control where the paper's switch happens; and while GPS
  could take over, pp-vision steers on the last vision path that passed equation 7 instead of an
  outlier frame (debounced, so control stays with it).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from hybridtrack.errors import HybridtrackError
from hybridtrack.maps.hdmap import HDMap
from hybridtrack.observer.actuator import ActuatorMonitor
from hybridtrack.observer.preview import TRACKERS, PreviewParams, cached_preview
from hybridtrack.observer.reliability import gps_reliable, lane_reliable
from hybridtrack.trackers.base import Observation, SteeringCommand, require_map
from hybridtrack.trackers.localization import (
    DeadReckoning,
    DeadReckoningParams,
    check_speed,
    gnss_pose,
    map_lateral_ahead,
    trends,
)
from hybridtrack.trackers.pp_plus import PurePursuitPlusGps, PurePursuitPlusVision
from hybridtrack.trackers.pure_pursuit import PP_VISION, PurePursuitGps, PurePursuitVision
from hybridtrack.trackers.stanley import StanleyGps
from hybridtrack.trackers.stanley_plus import ONE_GAIN, StanleyPlusGps
from hybridtrack.vehicle.params import VehicleParams


@dataclass(frozen=True)
class HybridParams:
    rate_hz: float = 20.0  # [Hz] the observer's cycle (pp-vision's rate)
    dwell: float = 0.0  # [s] minimum time with one tracker before another may take over
    blend_time: float = 0.0  # [s] cross-fade from the outgoing to the incoming command
    bumpless: bool = False  # start the incoming tracker's filter at the current steering
    lane_debounce: float = 0.0  # [s] a vision path must stay unreliable this long to count as unreliable
    anticipate: float = 0.0  # [s] a hand-over the map announces is blended in over this time before it
    vision_gate: bool = False  # with GPS reliable, pp-vision steers on the last vision path that passed eq. 7
    map_agreement: float = 0.0  # [m] with GPS reliable (or ``dr_agreement``), a vision path this far from the
    # map path 10 m ahead is not reliable (0: no check)
    dead_reckoning: bool = False  # the GPS trackers steer on a dead-reckoned pose while GNSS is unreliable
    foresee: bool = False  # hand over before the chosen tracker is predicted to leave its lane (preview.py)
    room_min: float = 0.1  # [m] a tracker predicted to keep less room than this ahead is about to fail
    stanley: str = "stanley-gps"  # the tracker in Table 3's Stanley row: stanley-gps (the paper's) or stanley-plus
    pure_pursuit: str = "pp"  # Table 3's Pure pursuit rows: "pp" (the paper's pp-vision, pp-gps) or "pp-plus"
    gps_row: str = "pp-gps"  # who steers in Table 3's pp-gps row (GPS 1, map 0, lane 0): "pp-gps" or "stanley-gps"
    # (the tracker in Stanley's row; then the GPS Pure pursuit only makes the minimal-risk stop)
    fix_check: bool = False  # with dead reckoning: a fix far from the pose it expects is not reliable (faults)
    minimal_risk_stop: bool = False  # with nothing to trust: stop steering on the dead-reckoned pose (faults)
    course_aiding: bool = False  # with dead reckoning: learn the IMU's yaw bias from the RTK track (faults)
    dr_agreement: bool = False  # without a fix: the map agreement and the vision gate use the dead-reckoned pose
    yaw_check: bool = False  # with dead reckoning: a jump of the IMU yaw its rate did not see is a bias step (faults)
    drift_aiding: bool = False  # with dead reckoning: follow a drifting gyro on the lane and with weak fixes (faults)
    doppler_course: bool = False  # with dead reckoning: the IMU's bias from the receiver's Doppler course without RTK
    time_from_position: bool = False  # with dead reckoning: its time limit runs from the last position measured
    steer_rate: bool = False  # with dead reckoning: the gyro's drift from the yaw rate the steering gives (faults)
    edge_stop: float = 0.0  # [m] brake while the footprint, on the pose trusted, is this close to the lane's
    # limits (0: no check; faults)
    edge_recovery: bool = False  # with the edge stop, and RTK: pp-vision near a limit hands over to the GPS
    # Stanley (which steers on the fix's cross-track and heading error)
    actuator_monitor: bool = False  # a derated steering (from the measured angle) caps the speed before swings


PAPER = HybridParams()
IMPROVED = HybridParams(dwell=0.3, blend_time=0.1, bumpless=True, lane_debounce=0.1, anticipate=0.5, vision_gate=True,
                        map_agreement=0.5, dead_reckoning=True, foresee=True, room_min=0.1, stanley="stanley-plus",
                        fix_check=True, minimal_risk_stop=True, course_aiding=True, yaw_check=True,
                        drift_aiding=True, dr_agreement=True, edge_stop=0.15, edge_recovery=True,
                        gps_row="stanley-gps", actuator_monitor=True, doppler_course=True,
                        time_from_position=True, steer_rate=True)
EDGE_HOLD = 1.0  # [s] the edge stop brakes (and the edge recovery holds) this long after it was last called for
EDGE_WINDOW = 1.0  # [s] the footprint's room over this last stretch gives its closing speed (a least-squares slope)
EDGE_TLC = 2.0  # [s] near a limit, the edge stop brakes when the footprint is predicted to cross it this soon ...
EDGE_CLOSING = 0.05  # [m/s] ... closing at least this fast (3 sigma of the slope's noise with RTK) ...
EDGE_FLOOR = 1.0 / 3.0  # ... or, with the full margin, when it keeps less than this share of it
AGREEMENT_AT = 10.0  # [m] ahead of the rear axle, where the vision path and the map path are compared


def stanley_for(name: str, vehicle: VehicleParams, hdmap: HDMap):
    """The tracker that fills Table 3's Stanley row: ``stanley-gps`` (the paper's) or ``stanley-plus``."""
    if name == "stanley-plus":
        return StanleyPlusGps(vehicle, hdmap, ONE_GAIN)
    if name == "stanley-gps":
        return StanleyGps(vehicle, hdmap)
    raise HybridtrackError(f"HybridParams.stanley must be stanley-gps or stanley-plus, got {name!r}")


def pure_pursuits_for(name: str, vehicle: VehicleParams, hdmap: HDMap) -> tuple:
    """The trackers that fill Table 3's two Pure pursuit rows (vision, GPS): the paper's ``pp-vision``
    and ``pp-gps`` ("pp"), or ``pp-plus-vision`` and ``pp-plus`` ("pp-plus", docs/trackers.md)."""
    if name == "pp-plus":
        return PurePursuitPlusVision(vehicle), PurePursuitPlusGps(vehicle, hdmap)
    if name == "pp":
        return PurePursuitVision(vehicle, PP_VISION), PurePursuitGps(vehicle, hdmap)
    raise HybridtrackError(f"HybridParams.pure_pursuit must be pp or pp-plus, got {name!r}")


def select(gps_ok: bool, complex_road: bool, lanes_ok: bool) -> str:
    """Paper Table 3."""
    if not gps_ok:
        return "pp-vision"
    if complex_road:
        return "stanley-gps"
    return "pp-vision" if lanes_ok else "pp-gps"


def choose(gps_ok: bool, dr_ok: bool, complex_road: bool, lanes_ok: bool, preview=None, station: float | None = None,
           speed: float = 0.0, room_min: float = 0.1, gps_row: str = "pp-gps") -> tuple[str, str]:
    """The tracker to hand control to, and why.

    Table 3 (:func:`select`), with ``gps_row`` (pp-gps or stanley-gps) in its pp-gps row; a trusted
    dead-reckoned pose (``dr_ok``) stands in for GPS where pp-vision has no reliable path; and with
    a ``preview`` (the foresight, read at ``station``),
    a tracker predicted to leave its lane within the road covered in the preview's horizon at
    ``speed`` gives way to the usable one predicted to keep its room (more than ``room_min``)
    longest.

    Examples
    --------
    >>> choose(gps_ok=True, dr_ok=False, complex_road=False, lanes_ok=False)
    ('pp-gps', 'gps=1 map=0 lane=0')
    >>> choose(False, True, False, False)[0]  # no GNSS, no vision path: dead reckoning stands in
    'pp-gps'
    >>> choose(True, False, False, False, gps_row="stanley-gps")[0]
    'stanley-gps'
    """
    why = f"gps={int(gps_ok)} map={int(complex_road)} lane={int(lanes_ok)}"
    wanted = select(gps_ok, complex_road, lanes_ok)
    if dr_ok and not lanes_ok:
        wanted, why = select(True, complex_road, False), why + " dead-reckoning"
    if wanted == "pp-gps" and gps_row != "pp-gps":
        wanted, why = gps_row, why + f" ({gps_row} in pp-gps's row)"
    pv = preview
    if pv is None or station is None:
        return wanted, why
    s = station
    # how far each tracker is predicted to keep its room, against the road the car covers in the horizon
    horizon = max(pv.p.min_ahead, speed * pv.p.horizon)
    mine = pv.fail_distance(wanted, s, room_min)
    if mine >= horizon:
        return wanted, why
    gps_trackers = (gps_row, "stanley-gps") if gps_ok or dr_ok else ()
    usable = [n for n in TRACKERS if (lanes_ok if n == "pp-vision" else n in gps_trackers)]
    best = max(usable, key=lambda n: (pv.fail_distance(n, s, room_min), pv.room_ahead(n, s)), default=wanted)
    theirs = pv.fail_distance(best, s, room_min)
    if theirs > mine:
        return best, why + f" foresee: {wanted} leaves its lane in {mine:.0f} m, {best} in {theirs:.0f} m"
    return wanted, why


def agrees_with_map(lanes, t: float, speed: float, hdmap: HDMap, station: float | None, pose,
                    tolerance: float) -> bool:
    """Whether the vision path ``lanes.path`` (vehicle frame, taken at ``lanes.stamp`` and moved on
    by ``speed`` to ``t``) and the map path (moved into the vehicle frame with ``pose``, GNSS or dead-reckoned;
    at ``station`` where the car is matched) agree within ``tolerance`` [m] at AGREEMENT_AT
    metres ahead. A wrong-lane path, a fit of a false blob, or a map that no longer matches the
    road fail this; a path that does not reach that far agrees (nothing to compare), one of a single
    point does not (it is no path to steer on)."""
    path = lanes.path
    if len(path) < 2:
        return False
    moved = speed * max(t - lanes.stamp, 0.0) if lanes.stamp is not None else 0.0
    x0, n = float(path[0, 0]), len(path)
    step = (float(path[-1, 0]) - x0) / (n - 1)  # the lane pipeline's 31 points are evenly spaced in x
    u = (AGREEMENT_AT + moved - x0) / step if step > 0.0 else -1.0
    if not 0.0 <= u <= n - 1:
        return True
    k = min(int(u), n - 2)
    a = u - k
    y_vision = (1.0 - a) * float(path[k, 1]) + a * float(path[k + 1, 1])
    i = hdmap.index(station + AGREEMENT_AT) if station is not None else hdmap.project(pose.x, pose.y).index
    # the map path's lateral offset where the vision path is read (the route point is about AGREEMENT_AT ahead)
    _, y_map = map_lateral_ahead(hdmap, i, pose.x, pose.y, pose.yaw, AGREEMENT_AT)
    return abs(y_vision - y_map) <= tolerance


def anticipate(steer: float, coming: SteeringCommand | None, wanted: str, hdmap: HDMap, station: float | None,
               speed: float, seconds: float, gps_ok: bool) -> float:
    """Blend in ``coming``, the command of the tracker the map will call for: where the complex
    flag changes less than ``seconds`` ahead at ``speed`` (from ``station``, with GPS reliable),
    its weight grows from 0 to 1 at the station of the change."""
    horizon = max(speed, 0.0) * seconds
    if station is None or not gps_ok or horizon <= 0.0:
        return steer
    d = hdmap.distance_to_complex_change(station, horizon)
    if d is None or coming is None or coming.steer is None or coming.source == wanted:
        return steer
    a = 1.0 - d / horizon
    return (1.0 - a) * steer + a * coming.steer


class Hybrid:
    """An observer over pp-vision, pp-gps and stanley-gps that hands control to one each cycle.

    Parameters
    ----------
    vehicle : VehicleParams
        The car (its three trackers and the foresight's model use it).
    hdmap : HDMap
        The road: the GPS trackers' path, the complex flag of Table 3, the foresight.
    params : HybridParams, optional
        ``PAPER`` (Table 3 exactly) or ``IMPROVED`` (None: ``IMPROVED``).

    Examples
    --------
    >>> from hybridtrack.maps import load_scenario
    >>> from hybridtrack.trackers import Observation
    >>> from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as car
    >>> hybrid = Hybrid(car, load_scenario("straight").hdmap, PAPER)
    >>> cmd = hybrid.command(Observation(t=0.0, speed=10.0))  # no GNSS and no vision path yet
    >>> cmd.steer is None, cmd.reason
    (True, 'degraded: GPS unreliable and no vision path')
    """

    needs = frozenset({"gnss", "imu", "camera"})

    def __init__(self, vehicle: VehicleParams, hdmap: HDMap, params: HybridParams | None = None,
                 name: str | None = None):
        self.p = params = params if params is not None else IMPROVED
        self.name = name or ("hybrid-paper" if params == PAPER else "hybrid")
        self.rate_hz = params.rate_hz
        self.hdmap = hdmap = require_map(hdmap, self.name)
        if params.gps_row not in ("pp-gps", "stanley-gps"):
            raise HybridtrackError(f"HybridParams.gps_row must be pp-gps or stanley-gps, got {params.gps_row!r}")
        vision, gps = pure_pursuits_for(params.pure_pursuit, vehicle, hdmap)
        self.trackers = {  # keyed by the roles of Table 3
            "pp-vision": vision,
            "pp-gps": gps,
            "stanley-gps": stanley_for(params.stanley, vehicle, hdmap),  # the role of Table 3's Stanley row
        }
        self.dr = None
        if params.dead_reckoning:
            drift = params.drift_aiding
            dr_params = DeadReckoningParams(course_aiding=params.course_aiding, yaw_check=params.yaw_check,
                                            slip_noise=drift, vision_walk=drift, weak_fixes=drift,
                                            float_fixes=drift, doppler_course=params.doppler_course,
                                            time_from_position=params.time_from_position,
                                            steer_rate=params.steer_rate)
            self.dr = DeadReckoning(hdmap, vehicle.gnss_x, hdmap.utm_zone, vehicle.rear_slip_gain, params=dr_params,
                                    cg_to_rear=vehicle.cg_to_rear, vehicle=vehicle)
            for name in ("pp-gps", "stanley-gps"):
                self.trackers[name].client.pose_source = self.dr.pose
        self._footprint = np.array(vehicle.footprint())
        ahead = PreviewParams(stanley=params.stanley, pure_pursuit=params.pure_pursuit)
        self.preview = cached_preview(hdmap, vehicle, ahead) if params.foresee else None
        self.actuator = ActuatorMonitor(vehicle, hdmap) if params.actuator_monitor else None
        self.reset()

    def reset(self, steer: float = 0.0) -> None:
        for t in self.trackers.values():
            t.reset(steer)
        self.active: str | None = None
        self._since = -1e9
        self._blend_from: float | None = None
        self._blend_start = 0.0
        self._last: dict[str, SteeringCommand] = {}
        self._next_run = dict.fromkeys(self.trackers, -1e9)
        self._steer = steer
        self._lane_bad_since: float | None = None
        self._good_lanes = None
        self._edge: tuple[float, str] | None = None  # (until when, why) the edge stop brakes
        self._near: tuple[float, str] | None = None  # (until when, why) the edge recovery holds
        self._rooms: deque = deque()  # (t, the footprint's room) over the last EDGE_WINDOW
        self.switches: list[dict] = []
        self.signals: tuple[bool, bool, bool] | None = None
        if self.dr is not None:
            self.dr.reset()
        if self.actuator is not None:
            self.actuator.reset()
        self._cycle_t: float | None = None  # when the last cycle ran (its command is obs.last_steer)

    def _run_all(self, obs: Observation, gps_ok: bool, lanes_reliable: bool) -> None:
        """Every tracker computes its command at its own rate from the same observation (with
        ``vision_gate`` and a pose to fall back on, ``gps_ok``, pp-vision keeps the last reliable
        vision path). ``lanes_reliable``: equation 7 on ``obs.lanes``."""
        vision_obs = obs
        if self.p.vision_gate:
            if lanes_reliable:
                self._good_lanes = obs.lanes
            elif gps_ok and self._good_lanes is not None:  # the last reliable path, moved with the odometry
                vision_obs = replace(obs, lanes=self._good_lanes)
        for name, trk in self.trackers.items():
            if obs.t + 1e-9 < self._next_run[name]:
                continue
            self._next_run[name] = obs.t + 1.0 / trk.rate_hz - 1e-6
            try:
                self._last[name] = trk.command(vision_obs if name == "pp-vision" else obs)
            except HybridtrackError as exc:
                self._last[name] = SteeringCommand(None, source=name, reason=str(exc))

    def _road_is_complex(self) -> bool:
        s = self.station
        return self.hdmap.is_complex(s) if s is not None else False

    @property
    def station(self) -> float | None:
        """[m] where on the map the GPS trackers last matched the car (None before their first command)."""
        return self.trackers["pp-gps"].station

    def command(self, obs: Observation) -> SteeringCommand:
        check_speed(obs.speed, f"{self.name}: ")  # a speed that is no speed: this cycle is skipped whole
        if self.actuator is not None:
            # the dead time is learnt only from this observer's own commands (``_steer``, the last it sent), not
            # as a shadow of another driver
            self.actuator.update(obs.t, obs.steer_angle, obs.last_steer, self._cycle_t, obs.last_steer == self._steer)
            self._cycle_t = obs.t
            motion = self.actuator.motion(obs.speed, obs.imu.yaw_rate if obs.imu is not None else None)
            for name in ("pp-vision", "stanley-gps"):  # the trackers in control steer from where the car will be
                self.trackers[name].motion = motion
        gps_ok = gps_reliable(obs.gnss, obs.t)
        eq7 = lane_reliable(obs.lanes)
        fix = None  # the GNSS pose now, computed once for the checks that need it
        if gps_ok and (self.dr is not None or self.p.map_agreement > 0.0 or self.p.edge_stop > 0.0):
            client = self.trackers["pp-gps"].client
            try:
                fix = gnss_pose(obs, client.lever_x, client.utm_zone, client.params,
                                self.dr.yaw_correction if self.dr is not None else 0.0)
            except HybridtrackError:
                fix = None
        if fix is not None and self.p.fix_check and self.dr is not None and not self.dr.plausible(obs, fix):
            gps_ok, fix = False, None  # RTK fixed, but not where the car can be: a multipath jump, a frozen output
        if eq7 and self.p.map_agreement > 0.0:
            pose, tolerance = fix, self.p.map_agreement
            if pose is None and self.p.dr_agreement and self.dr is not None and self.dr.trusted:
                try:  # no fix to compare with: the filter's own pose (not last cycle's fix), within its uncertainty
                    pose, tolerance = self.dr.best_guess(obs), tolerance + 3.0 * self.dr.sigma
                except HybridtrackError:
                    pose = None
            if pose is not None:
                eq7 = agrees_with_map(obs.lanes, obs.t, obs.speed, self.hdmap, self.station, pose, tolerance)
        dr_ok = False
        if self.dr is not None:
            self.dr.update(obs, gps_ok, eq7, fix)
            dr_ok = not gps_ok and self.dr.trusted
        self._run_all(obs, gps_ok or (self.p.dr_agreement and dr_ok), eq7)
        lanes_ok = self._lanes_ok(obs, eq7)
        complex_road = self._road_is_complex()
        wanted, why = choose(gps_ok, dr_ok, complex_road, lanes_ok, self.preview, self.station, obs.speed,
                             self.p.room_min, self.p.gps_row)
        self.signals = (gps_ok, complex_road, lanes_ok)  # the three signals of Table 3, this cycle
        if self.p.edge_stop > 0.0:
            self._watch_edge(obs, fix if gps_ok else None, dr_ok and not lanes_ok)
        braking = self._edge is not None and obs.t <= self._edge[0]
        recovering = (self.p.edge_recovery and gps_ok and wanted == "pp-vision" and self._near is not None
                      and obs.t <= self._near[0])
        if recovering:  # pp-vision took the car near a limit: Stanley on the fix steers it back
            wanted, why = "stanley-gps", why + f" edge recovery: {self._near[1]}"
        if (wanted != self.active and self.active is not None and obs.t - self._since < self.p.dwell
                and not recovering):
            held = self._last.get(self.active)
            if held is not None and held.steer is not None:
                wanted = self.active  # dwell: no switch yet (unless the tracker in control has no command)
        if wanted != self.active:
            if self.p.bumpless and self.active is not None:
                self._restart(wanted)
                self._last[wanted] = self._fresh(wanted, obs)
            incoming = self._last.get(wanted)
            jump = None if incoming is None or incoming.steer is None else incoming.steer - self._steer
            self.switches.append({"t": obs.t, "from": self.active, "to": wanted, "why": why, "steer_jump": jump})
            self._blend_from = self._steer if self.p.blend_time > 0 and self.active is not None else None
            self._blend_start = obs.t
            self.active, self._since = wanted, obs.t
        cmd = self._last.get(wanted)
        if cmd is None or cmd.steer is None:
            reason = "degraded: GPS unreliable and no vision path" if not gps_ok else (cmd.reason if cmd else "")
            return self._minimal_risk_stop(obs, reason) or SteeringCommand(None, source=wanted, reason=reason)
        steer = cmd.steer
        if self.p.anticipate > 0.0:
            coming = self._last.get(select(gps_ok, not complex_road, lanes_ok))
            steer = anticipate(steer, coming, wanted, self.hdmap, self.station, obs.speed, self.p.anticipate, gps_ok)
        if self._blend_from is not None:
            a = min((obs.t - self._blend_start) / self.p.blend_time, 1.0)
            steer = (1.0 - a) * self._blend_from + a * steer
            if a >= 1.0:
                self._blend_from = None
        self._steer = steer
        if braking:
            # steer on as chosen, and brake (held a while: the footprint swings back and forth
            # across the margin as the car yaws): a minimal-risk stop tried before the lane is left
            return SteeringCommand(steer, source=wanted, reason=f"{why} edge: {self._edge[1]}", stop=True)
        cap = self.actuator.cap(self.station, obs.speed) if self.actuator is not None else None
        if cap is not None and cap < obs.speed:
            a = self.actuator
            why += f" actuator: {a.rate:.2f} rad/s, dead time +{a.extra:.2f} s, speed capped to {cap:.1f} m/s"
        return SteeringCommand(steer, source=wanted, reason=why, speed=cap)

    def _watch_edge(self, obs: Observation, fix, dr_ok: bool) -> None:
        """The edge stop and the edge recovery, from the footprint's room to the lane's limits
        (``_edge_room``) and its closing speed: near a limit (within the margin) the recovery is
        called for; departing (near, and predicted to cross within ``EDGE_TLC``, or nearer than
        ``EDGE_FLOOR`` of the full margin) the stop. A car that holds a steady distance inside the
        margin (a narrow lane, a tracker's usual error in a curve), or where even a car on the route
        keeps less than twice the margin (a narrow lane in a hairpin: within the pose's and the
        footprint's noise), is braked only while it is seen closing in."""
        edge = self._edge_room(obs, fix, dr_ok)
        if edge is None:
            self._rooms.clear()
            return
        room, margin, side = edge
        rooms = self._rooms
        rooms.append((obs.t, room))
        while rooms[0][0] < obs.t - EDGE_WINDOW - 1e-9:
            rooms.popleft()
        if room >= margin:
            return
        where = f"{side} limit {room:.2f} m away"
        self._near = (obs.t + EDGE_HOLD, where)
        closing = self._closing_speed()
        tlc = room / closing if closing > 0.0 else math.inf
        if (closing >= EDGE_CLOSING and tlc < EDGE_TLC) or (margin >= self.p.edge_stop and room < EDGE_FLOOR * margin):
            self._edge = (obs.t + EDGE_HOLD, where + (f", crossing in {tlc:.1f} s" if tlc < math.inf else ""))

    def _closing_speed(self) -> float:
        """[m/s] how fast the footprint's room shrinks: the least-squares slope over ``EDGE_WINDOW``
        (0 with fewer than three samples)."""
        return -trends(self._rooms)[0] if len(self._rooms) >= 3 else 0.0

    def _edge_room(self, obs: Observation, fix, dr_ok: bool) -> tuple[float, float, str] | None:
        """(room [m] the car's footprint keeps to the nearer limit of its lane, the margin, that
        side), on the GNSS pose (``fix``) or else the filter's trusted pose (``dr_ok``: only where
        no vision path steers, as its error can be that large); None with no pose to judge by. The
        margin is ``edge_stop``, or half the room a car on the route keeps there where that is less
        (a narrow lane in a tight turn: the front corner swings out)."""
        pose = fix
        if pose is None and dr_ok:
            try:
                pose = self.dr.pose(obs)
            except HybridtrackError:
                return None
        s = self.station
        if pose is None or s is None:
            return None
        left, right = self.hdmap.corridor_excess(pose.x, pose.y, pose.yaw, self._footprint, s)
        room, margin = -max(left, right), self.p.edge_stop
        if room < margin:
            x, y, yaw = self.hdmap.pose_at(s)
            margin = min(margin, 0.5 * max(-max(self.hdmap.corridor_excess(x, y, yaw, self._footprint, s)), 0.0))
        return room, margin, "left" if left > right else "right"

    def _minimal_risk_stop(self, obs: Observation, why: str) -> SteeringCommand | None:
        """Nothing to trust (``minimal_risk_stop``): brake to a standstill steering pp-gps on the
        dead-reckoned pose, trusted or not (the best estimate there is: over a stopping distance
        its error stays small), rather than holding the last steering; None without any estimate."""
        if not self.p.minimal_risk_stop or self.dr is None or self.dr.z is None:
            return None
        client = self.trackers["pp-gps"].client
        source = client.pose_source
        client.pose_source = self.dr.best_guess
        try:
            cmd = self.trackers["pp-gps"].command(obs)
        except HybridtrackError:
            return None
        finally:
            client.pose_source = source
        if cmd.steer is None:
            return None
        self._steer = cmd.steer
        return SteeringCommand(cmd.steer, source="pp-gps", reason=f"minimal-risk stop ({why})", stop=True)

    def _lanes_ok(self, obs: Observation, ok: bool) -> bool:
        """Equation 7 (``ok``), with a short debounce while a vision path still exists: one outlier
        frame (a spurious line fit) does not hand control away; a missing path does at once, and so
        does an outlier before the vision gate has a reliable path to steer on instead."""
        no_fallback = self.p.vision_gate and self._good_lanes is None  # the gate has no reliable path yet
        if ok or self.p.lane_debounce <= 0.0 or obs.lanes is None or obs.lanes.path is None or no_fallback:
            self._lane_bad_since = None
            return ok
        if self._lane_bad_since is None:
            self._lane_bad_since = obs.t
        return obs.t - self._lane_bad_since < self.p.lane_debounce

    def _restart(self, name: str) -> None:
        """Bumpless: the incoming tracker's filter starts at the current steering; a GPS tracker
        keeps its map match (matched afresh, a road that crosses itself could put the car on the
        other branch)."""
        trk = self.trackers[name]
        if hasattr(trk, "station"):
            trk.reset(self._steer, trk.station)
        else:
            trk.reset(self._steer)

    def _fresh(self, name: str, obs: Observation) -> SteeringCommand:
        try:
            return self.trackers[name].command(obs)
        except HybridtrackError as exc:
            return SteeringCommand(None, source=name, reason=str(exc))


def make_hybrid_paper(vehicle: VehicleParams, hdmap: HDMap) -> Hybrid:
    """``hybrid-paper``: Table 3 exactly, instant switch."""
    return Hybrid(vehicle, hdmap, PAPER, "hybrid-paper")


def make_hybrid(vehicle: VehicleParams, hdmap: HDMap, params: HybridParams | None = None) -> Hybrid:
    """``hybrid``: ``IMPROVED`` unless ``params`` say otherwise."""
    return Hybrid(vehicle, hdmap, params, "hybrid")

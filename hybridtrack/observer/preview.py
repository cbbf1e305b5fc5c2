"""Where each tracker is predicted to leave its lane: closed-loop rollouts on the car's own model.

Once per map, the observer drives each of the three trackers along the route in a model of its
own car: the real tracker objects (their look-ahead, filters and gains), the dynamic single-track
model with the car's tyres and the road's bank, the steering actuator's dead time, lag and rate
limit, at the speed the car's longitudinal controller plans from the map's limits. The GPS
trackers get the pose the car would compute (a fix one GNSS period plus latency old, with RTK and
IMU noise, carried on along the yaw); pp-vision gets the ideal vision path: the lane centre out to
where the top view still holds a painted point of the ego lane's lines (29.9 m ahead, 6 m either
side), and none where neither line is painted. Every step records the footprint's room to the
limits it must keep to (the lane corridor, at most ``lane_slack`` past the ego lane's lines); where
it runs out the rollout is put back on the path and goes on. For the GPS trackers the room is
also capped by their oscillation at that speed (``_oscillation_room``).

This uses only what the car knows (its map, its own vehicle model, sensors and trackers), never
the simulator's state, so it is a forecast: the observer asks how far ahead the tracker it would
choose is predicted to keep its room (``fail_distance``; docs/observer.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridtrack.errors import HybridtrackError
from hybridtrack.maps.hdmap import MARKING_CODES, HDMap
from hybridtrack.trackers.localization import N_WAYPOINTS
from hybridtrack.trackers.pp_plus import LOOKAHEAD_GPS, LOOKAHEAD_VISION, Lookahead
from hybridtrack.trackers.pure_pursuit import PP_GPS, PP_VISION, PurePursuit
from hybridtrack.trackers.stanley import STANLEY, Stanley
from hybridtrack.trackers.stanley_plus import ONE_GAIN, StanleyPlusGps
from hybridtrack.units import G
from hybridtrack.vehicle.actuator import SteeringActuator
from hybridtrack.vehicle.longitudinal import SpeedController
from hybridtrack.vehicle.models import Idx, VehicleModel
from hybridtrack.vehicle.params import VehicleParams

RUNOUT = 30.0  # [m] the route's last metres are map run-out (as in the simulator)
VIEW_X = (3.0, 29.9)  # [m] the top view's reach ahead of the rear axle (the near rows the camera cannot see)
VIEW_Y = 6.0  # [m] half-width of the top view
TRACKERS = ("pp-vision", "pp-gps", "stanley-gps")
GPS_TRACKERS = ("pp-gps", "stanley-gps")


@dataclass(frozen=True)
class PreviewParams:
    dt: float = 0.05  # [s] rollout step (the observer's cycle)
    grid: float = 1.0  # [m] station grid of the predicted room
    horizon: float = 2.5  # [s] of driving at the planned speed that the observer looks ahead
    min_ahead: float = 15.0  # [m] it looks at least this far
    gnss_period: float = 0.1  # [s] the receiver's 10 Hz
    gnss_latency: float = 0.05  # [s] measurement to the control computer (SPEC section 3)
    gnss_sigma: float = 0.0127  # [m] per axis, RTK fixed: (1 cm + 1 ppm of a 5 km baseline) CEP / 1.1774
    yaw_sigma: float = math.radians(0.1)  # [rad] IMU yaw noise (HWT901B: 0.1 deg dynamic)
    yaw_rate_sigma: float = math.radians(0.1)  # [rad/s] its gyro noise (sensors/imu.py)
    seed: int = 0  # of the rollout's sensor noise (a forecast is repeatable)
    speed_band: float = 10.0  # [km/h] a GPS tracker's oscillation is taken per band of speed, times
    oscillation_pp_gps: float = 1.5  # this for pp-gps and
    oscillation_stanley: float = 3.0  # for stanley-gps and
    oscillation_stanley_plus: float = 1.0  # for stanley-plus (all calibrated on the tuning roads: docs/observer.md)
    straight_radius: float = 300.0  # [m] ... measured where the road is straighter than this
    lane_slack: float = 0.3  # [m] how far past the ego lane's lines a forecast may go (see _lane_limits)
    stanley: str = "stanley-gps"  # the tracker in Table 3's Stanley row (HybridParams.stanley)
    pure_pursuit: str = "pp"  # the trackers in its Pure pursuit rows (HybridParams.pure_pursuit)


class Preview:
    """Predicted room [m] of the footprint to its limits, per tracker and 1 m station."""

    def __init__(self, hdmap: HDMap, vehicle: VehicleParams, params: PreviewParams | None = None,
                 trackers: tuple[str, ...] = TRACKERS):
        self.hdmap = hdmap
        self.vehicle = vehicle
        self.p = params or PreviewParams()
        self.bank = hdmap.bank
        self.v_plan = SpeedController(hdmap.speed_limit).profile
        self._lines = self._ego_lines()
        self._limits = self._lane_limits()
        self.n_grid = int(hdmap.length / self.p.grid) + 1
        self.lateral: dict[str, np.ndarray] = {}  # [m] the rollout's lateral offset from the path, per grid station
        self.room = {name: self._rollout(name) for name in trackers}
        for name in GPS_TRACKERS:
            if name in self.room:
                self.room[name] = np.minimum(self.room[name], self._oscillation_room(name))
        self.ahead = {name: self._min_ahead(r) for name, r in self.room.items()}
        self._next_bad: dict[tuple[str, float], list[float]] = {}

    def room_ahead(self, name: str, s: float) -> float:
        """The smallest predicted room [m] for ``name`` from station s over the look-ahead window."""
        g = min(max(int(s / self.p.grid), 0), self.n_grid - 1)
        return float(self.ahead[name][g])

    def fail_distance(self, name: str, s: float, room_min: float) -> float:
        """[m] from station s to where ``name`` is first predicted to keep less room than
        ``room_min`` (0 if it already does there, inf if nowhere further on)."""
        table = self._next_bad.get((name, room_min))
        if table is None:  # computed once per threshold
            table = self._next_bad[(name, room_min)] = distances_to_bad(self.room[name], room_min, self.p.grid)
        g = min(max(int(s / self.p.grid), 0), self.n_grid - 1)
        return table[g]

    # --- the rollout ---
    def _ego_lines(self) -> tuple[np.ndarray, np.ndarray]:
        """Per route sample: is the ego lane's left / right line painted (solid, dashed or faint)?"""
        hd = self.hdmap
        n = len(hd.route.s)
        half = hd.lane_width / 2.0
        out = (np.zeros(n, dtype=bool), np.zeros(n, dtype=bool))
        for b in hd.boundaries:
            idx = np.clip(np.rint(b.s / (hd.route.s[1] - hd.route.s[0])).astype(int), 0, n - 1)
            for side, arr in ((1.0, out[0]), (-1.0, out[1])):
                mine = np.abs(b.offset - side * half[idx]) < 1e-6
                arr[idx[mine]] = b.marking[mine] != MARKING_CODES["none"]
        return out

    def _lane_limits(self) -> tuple[list[float], list[float]]:
        """Per route sample, the left and right limits the forecast protects: the lane corridor, but
        no further than ``lane_slack`` beyond the ego lane's own lines (a tracker that drifts into
        the next lane is failing too, and hands over badly), except inside an intersection box."""
        hd = self.hdmap
        half = hd.lane_width / 2.0 + self.p.lane_slack
        box = hd.tags["intersection"]
        left = np.where(box, hd.corridor_left, np.minimum(hd.corridor_left, half))
        right = np.where(box, hd.corridor_right, np.minimum(hd.corridor_right, half))
        return left.tolist(), right.tolist()

    def _vision_path(self, i: int, x: float, y: float, yaw: float) -> np.ndarray | None:
        """The ideal vision path from the pose: the lane centre in the vehicle frame out to the
        farthest painted ego line point the top view holds; None if no line is in view."""
        r = self.hdmap.route
        idx = np.arange(i, min(i + 360, len(r.s)), 10)
        c, sn = math.cos(yaw), math.sin(yaw)
        dx, dy = r.x[idx] - x, r.y[idx] - y
        cx, cy = c * dx + sn * dy, -sn * dx + c * dy  # the lane centre, vehicle frame
        rel = r.yaw[idx] - yaw
        nx, ny = -np.sin(rel), np.cos(rel)  # the route's left normal, vehicle frame
        half = self.hdmap.lane_width[idx] / 2.0
        reach = -1.0
        for side, painted in ((1.0, self._lines[0][idx]), (-1.0, self._lines[1][idx])):
            lx, ly = cx + side * half * nx, cy + side * half * ny
            seen = painted & (lx >= VIEW_X[0]) & (lx <= VIEW_X[1]) & (np.abs(ly) <= VIEW_Y)
            if seen.any():
                reach = max(reach, float(lx[seen].max()))
        if reach < VIEW_X[0] + 4.0:
            return None
        keep = (cx >= 0.0) & (cx <= reach)
        first_back = np.flatnonzero(np.diff(cx) <= 0.0)
        if len(first_back):
            keep[first_back[0] + 1 :] = False
        if keep.sum() < 2:
            return None
        return np.ascontiguousarray(np.column_stack([cx[keep], cy[keep]]))

    def _rollout(self, name: str) -> np.ndarray:
        hd, veh, p = self.hdmap, self.vehicle, self.p
        r = hd.route
        room = np.full(self.n_grid, np.inf)
        lateral = self.lateral[name] = np.full(self.n_grid, np.nan)
        plus = name == "stanley-gps" and p.stanley == "stanley-plus"
        if plus:
            stanley = StanleyPlusGps(veh, hd, ONE_GAIN)  # as in the hybrid's Stanley row
            rate = stanley.rate_hz
        elif name == "stanley-gps":
            stanley = Stanley(veh, STANLEY)
            rate = STANLEY.rate_hz
        else:
            params = PP_VISION if name == "pp-vision" else PP_GPS
            pp = PurePursuit(veh, params)
            rate = params.rate_hz
        look = None  # pp-plus's look-ahead rule, with its state
        if p.pure_pursuit == "pp-plus" and name in ("pp-vision", "pp-gps"):
            look = Lookahead(LOOKAHEAD_VISION if name == "pp-vision" else LOOKAHEAD_GPS)
        left, right = self._limits
        model = VehicleModel(veh, "dynamic")
        actuator = SteeringActuator(veh, p.dt)
        speed = SpeedController(hd.speed_limit)
        corners = veh.footprint()
        lag_gain = (1.0 - math.exp(-p.dt / veh.steer_lag)) / p.dt
        max_rate = veh.max_steer_rate
        end = hd.length - RUNOUT
        s, cmd, t, next_cmd = 0.0, 0.0, 0.0, 0.0

        anchored = [-1]

        def anchor(i: int, v: float) -> list[float]:
            if i <= anchored[0]:  # anchored here last time (too slow to pass a sample in one step): move on
                i = min(anchored[0] + 1, len(r.s) - 1)
            anchored[0] = i
            d = math.atan(veh.wheelbase * float(r.kappa[i]))
            if name == "stanley-gps":
                stanley.reset(d)
            else:
                pp.reset(d)
                if look is not None:
                    look.reset()
            actuator.reset(d)
            return model.initial(float(r.x[i]), float(r.y[i]), float(r.yaw[i]), v, d)

        state = anchor(0, float(self.v_plan[0]))
        lever = veh.gnss_x
        fix_age = p.gnss_period + p.gnss_latency  # the age of the newest fix at a GPS tracker's cycle
        lag_steps = max(1, round(fix_age / p.dt))
        fixes: list[tuple[float, float]] = []  # antenna positions of the last lag_steps steps, oldest first
        noise = np.random.default_rng([p.seed, TRACKERS.index(name) if name in TRACKERS else 9])
        while s < end:
            st = model.state(state, t)
            x, y, yaw, v = st.x, st.y, st.yaw, st.v
            c, sn = math.cos(yaw), math.sin(yaw)
            ex, ey = noise.normal(0.0, p.gnss_sigma, 2)
            fixes.append((x + c * lever + ex, y + sn * lever + ey))
            if len(fixes) > lag_steps + 1:
                fixes.pop(0)
            proj = hd.project(x, y, s)
            s, i = proj.s, proj.index
            e = proj.lateral
            free = math.inf  # each corner projected onto the route near its own station, against the limits there
            for cx, cy in corners:
                q = hd.project(x + c * cx - sn * cy, y + sn * cx + c * cy, s + cx)
                free = min(free, left[q.index] - q.lateral, right[q.index] + q.lateral)
            g = min(int(s / p.grid), self.n_grid - 1)
            lateral[g] = e
            if free < room[g]:
                room[g] = free
            if free < 0.0:  # predicted to leave the lane here: back onto the path, and on
                state = anchor(i, v)
                cmd = state[Idx.steer]
                fixes.clear()
            if t + 1e-9 >= next_cmd:
                next_cmd += 1.0 / rate
                try:
                    if name == "pp-vision":
                        path = self._vision_path(i, x, y, yaw)
                        if path is None:  # no painted line in view: pp-vision has no path here
                            room[g] = -math.inf
                            state = anchor(i, v)
                            cmd = state[Idx.steer]
                        else:
                            # (the ideal path ends where the lines are seen)
                            ld = None if look is None else look.along(path, 0, len(path), 0.0, 0.0, v,
                                                                      float(path[-1, 0]), 1.0 / rate)
                            cmd = pp.steer_window(path, 0, len(path), 0.0, 0.0, 0.0, v, 0.0, ld)
                    else:  # the pose as the car computes it: the fix of one GNSS period ago carried on
                        fx, fy = fixes[0] if fixes else (x + c * lever, y + sn * lever)
                        yaw_m = yaw + noise.normal(0.0, p.yaw_sigma)
                        c, sn = math.cos(yaw_m), math.sin(yaw_m)
                        gx = fx - c * lever + v * fix_age * c
                        gy = fy - sn * lever + v * fix_age * sn
                        gs = hd.project(gx, gy, s).s
                        rows, lo = hd.waypoints(gs, N_WAYPOINTS)
                        if name == "pp-gps":
                            ld = None if look is None else look.along(rows, lo, lo + N_WAYPOINTS, gx, gy, v,
                                                                      math.inf, 1.0 / rate)
                            cmd = pp.steer_window(rows, lo, lo + N_WAYPOINTS, gx, gy, yaw_m, v, 1.0, ld)
                        elif plus:  # with the IMU's yaw rate and its gyro noise
                            r_m = st.yaw_rate + noise.normal(0.0, p.yaw_rate_sigma)
                            cmd = stanley.steer_window(rows, lo, lo + N_WAYPOINTS, gx, gy, yaw_m, v, r_m, gs)
                        else:
                            cmd = stanley.steer_window(rows, lo, lo + N_WAYPOINTS, gx, gy, yaw_m, v)
                except HybridtrackError:
                    break  # the route's end: no path ahead
            actuator.push(cmd)
            # the actuator's first-order lag, exact over the step (its Euler form at 0.05 s would be too quick)
            d = state[Idx.steer]
            u = (actuator.delayed_command - d) * lag_gain
            u = max_rate if u > max_rate else -max_rate if u < -max_rate else u
            state = model.step(state, u, speed.accel(s, v), p.dt, a_lat=G * math.sin(float(self.bank[i])))
            t += p.dt
        return room

    def _oscillation_room(self, name: str) -> np.ndarray:
        """The room left to a centred car once a GPS tracker's oscillation has grown: at every
        station, a calibrated factor times the largest lateral deviation its rollout showed at
        that speed (10 km/h bands) on a straight stretch anywhere on the road. A sensor-noise-driven
        oscillation (Stanley above about 50 km/h) grows wherever the car drives that fast, not only
        where the rollout happened to show it."""
        hd, p = self.hdmap, self.p
        idx = np.minimum(np.rint(np.arange(self.n_grid) * p.grid / (hd.route.s[1] - hd.route.s[0])).astype(int),
                         len(hd.route.s) - 1)
        band = (self.v_plan[idx] * 3.6 // p.speed_band).astype(int)
        lateral = np.abs(np.nan_to_num(self.lateral[name], nan=0.0))
        # where the road is straight for 20 m either way, a deviation is the tracker's own oscillation
        kappa = np.abs(hd.route.kappa[idx])
        k = int(round(20.0 / p.grid))
        padded = np.concatenate([np.full(k, np.inf), kappa, np.full(k, np.inf)])
        straight = np.lib.stride_tricks.sliding_window_view(padded, 2 * k + 1).max(axis=1) < 1.0 / p.straight_radius
        amplitude = np.zeros(self.n_grid)
        for b in np.unique(band):
            m = band == b
            if (m & straight).any():
                amplitude[m] = lateral[m & straight].max()
        left, right = (np.asarray(a)[idx] for a in self._limits)
        centred = np.minimum(left, right) - self.vehicle.width / 2.0
        if name == "pp-gps":
            factor = p.oscillation_pp_gps
        else:
            factor = p.oscillation_stanley_plus if p.stanley == "stanley-plus" else p.oscillation_stanley
        return centred - factor * amplitude

    def _min_ahead(self, room: np.ndarray) -> np.ndarray:
        """Per grid station: the smallest room over the next max(min_ahead, v * horizon) metres."""
        p = self.p
        hd = self.hdmap
        out = np.empty(self.n_grid)
        for g in range(self.n_grid):
            v = float(self.v_plan[hd.index(g * p.grid)])
            k = int(math.ceil(max(p.min_ahead, v * p.horizon) / p.grid))
            out[g] = room[g : g + k + 1].min()
        return out


def distances_to_bad(room: np.ndarray, room_min: float, grid: float) -> list[float]:
    """[m] from each grid station to the first one (itself included) where ``room`` is below
    ``room_min``; inf where there is none further on. A list, as it is read every cycle.

    >>> distances_to_bad(np.array([1.0, 1.0, 0.0, 1.0]), 0.1, 2.0)
    [4.0, 2.0, 0.0, inf]
    """
    bad = room < room_min
    n = len(room)
    nxt = np.full(n + 1, np.inf)
    for g in range(n - 1, -1, -1):
        nxt[g] = g if bad[g] else nxt[g + 1]
    return ((nxt[:-1] - np.arange(n)) * grid).tolist()


def cached_preview(hdmap: HDMap, vehicle: VehicleParams, params: PreviewParams | None = None) -> Preview:
    """The Preview of a map for a vehicle, computed once per map object (the reference run's
    shadows and the drive of a campaign share the scenario)."""
    key = ("preview", vehicle, params or PreviewParams())
    if key not in hdmap.derived:
        hdmap.derived[key] = Preview(hdmap, vehicle, params)
    return hdmap.derived[key]


__all__ = ["TRACKERS", "Preview", "PreviewParams", "cached_preview"]

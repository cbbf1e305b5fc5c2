"""The vehicle's pose from GNSS (parsed NMEA) and IMU yaw, as the GPS trackers compute it.

The fix gives the antenna position; the lever arm is removed with the IMU yaw, and the pose is
carried forward from the fix's time stamp to now with the wheel speed (dead reckoning over the
10 Hz gap and the GNSS latency). Stale or missing data raise ObservationError.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hybridtrack.errors import ObservationError
from hybridtrack.geo import course_to_grid_yaw, fix_to_utm, meridian_convergence
from hybridtrack.trackers.base import MAX_SPEED, Observation
from hybridtrack.trackers.heading import RTK_FIXED, HeadingBias, HeadingParams, YawModel, rear_slip
from hybridtrack.units import G, wrap_angle
from hybridtrack.vehicle.params import VehicleParams

N_WAYPOINTS = 30  # the paper's global path: 30 map points, 1 m apart
LEFT_LINE, RIGHT_LINE = 2, 3  # the lane pipeline's labels of the ego lane's lines (lanes.pipeline.LANE_LABELS)
RTK_FLOAT = 5  # GGA fix quality of an RTK float solution (RTK_FIXED: 4, in trackers/heading.py)


@dataclass(frozen=True)
class LocalizationParams:
    max_gnss_age: float = 0.5  # [s] older fixes are stale
    max_imu_age: float = 0.1  # [s]
    # beyond the paper (stanley-plus): the IMU yaw at the cycle's time, without the bias the RTK track shows
    yaw_to_now: bool = False  # the IMU yaw carried on to the cycle's time with its yaw rate
    heading: HeadingParams | None = None  # the IMU yaw's bias learned from the RTK track (trackers/heading.py)


class Pose(NamedTuple):  # a tuple: made every cycle, several times faster than a frozen dataclass
    x: float  # [m] rear axle, UTM
    y: float
    yaw: float  # [rad]
    v: float  # [m/s]


def speed_ok(speed: float) -> bool:
    """A wheel speed that is one: finite and within +-MAX_SPEED."""
    return math.isfinite(speed) and abs(speed) <= MAX_SPEED


def check_speed(speed: float, who: str = "") -> None:
    """ObservationError (its message led by ``who``) unless ``speed_ok``."""
    if not speed_ok(speed):
        raise ObservationError(f"{who}speed must be finite and within +-{MAX_SPEED:.0f} m/s, got {speed}")


def check_motion(obs: Observation) -> None:
    check_speed(obs.speed)
    if obs.imu is not None and not math.isfinite(obs.imu.yaw):
        raise ObservationError(f"IMU yaw is not finite: {obs.imu.yaw}")


def gnss_pose(obs: Observation, lever_x: float, utm_zone: int, params: LocalizationParams,
              yaw_offset: float = 0.0) -> Pose:
    """The rear-axle pose now from the latest fix and IMU sample (``yaw_offset`` [rad]: a known bias
    taken off the IMU yaw first). It runs every cycle of both GPS trackers, so ``check_motion``,
    ``fix_to_utm``'s shortcut and ``antenna_to_rear_axle`` are written out here (their calls cost
    1-2 us inside the loop, where the budget is 30 us)."""
    v, fix, imu = obs.speed, obs.gnss, obs.imu
    if not math.isfinite(v):
        raise ObservationError(f"speed is not finite: {v}")
    if imu is None:
        raise ObservationError("no IMU sample yet")
    yaw = imu.yaw - yaw_offset if yaw_offset else imu.yaw
    imu_age = obs.t - imu.stamp
    if imu_age > params.max_imu_age:
        raise ObservationError(f"IMU data is stale ({imu_age:.2f} s old)")
    if params.yaw_to_now and imu_age > 0.0:
        yaw += imu.yaw_rate * imu_age  # a sample 10 ms old lags 0.1 deg in a 53 m curve at 30 km/h
    if not math.isfinite(yaw):  # (carried on to now: the yaw rate too)
        raise ObservationError(f"IMU yaw is not finite: {imu.yaw} (yaw rate {imu.yaw_rate})")
    if fix is None or fix.stamp is None:
        raise ObservationError("no GNSS fix yet")
    if not fix.has_position:
        raise ObservationError(f"GNSS has no position (fix quality {fix.quality})")
    age = obs.t - fix.stamp
    if age > params.max_gnss_age:
        raise ObservationError(f"GNSS data is stale ({age:.2f} s old)")
    ax, ay = fix.utm if fix.utm is not None else fix_to_utm(fix, utm_zone)
    if not (math.isfinite(ax) and math.isfinite(ay) and math.isfinite(age)):
        raise ObservationError(f"GNSS position or stamp is not finite ({ax}, {ay}; {age} s old)")
    # the antenna's lever arm removed, then carried forward over the fix's age with the wheel speed
    c, sn = math.cos(yaw), math.sin(yaw)
    step = v * age if age > 0.0 else 0.0
    return Pose(ax - c * lever_x + step * c, ay - sn * lever_x + step * sn, yaw, v)


REMATCH_LATERAL = 10.0  # [m] a match this far from the route is not the car's: it is matched afresh (the
# distance at which HDMap.project also stops following its hint; not imported: maps.hdmap loads yaml)


def map_lateral_ahead(hdmap, i: int, x: float, y: float, yaw: float, at: float) -> tuple[float, float]:
    """Route sample ``i`` seen from the pose (x, y, yaw): how far ahead of it the sample lies [m], and
    the route's lateral offset [m, + left] in the pose's frame ``at`` metres ahead (carried on from the
    sample along the route's direction there). The vision checks compare a lane path with this."""
    r = hdmap.route
    dx, dy = float(r.x[i]) - x, float(r.y[i]) - y
    c, sn = math.cos(yaw), math.sin(yaw)
    ahead, left = c * dx + sn * dy, -sn * dx + c * dy
    return ahead, left + (at - ahead) * math.tan(float(r.yaw[i]) - yaw)


def trends(samples) -> list[float]:
    """The least-squares slopes of each value of samples (t, v1, v2, ...) against t: how fast each
    moves [unit/s] over them."""
    t, *values = np.array(samples).T
    t = t - t.mean()
    tt = max(float(t @ t), 1e-12)
    return [float(t @ (v - v.mean())) / tt for v in values]


def follow(hdmap, x: float, y: float, s_hint: float | None, window: float = 8.0):
    """The map match of (x, y) followed from ``s_hint`` (so that a road crossing itself keeps the
    car on its branch), or matched afresh over the whole route when the followed one is more than
    ``REMATCH_LATERAL`` from the route: after a long gap (no pose for a kilometre of pp-vision, a
    re-anchored filter) the hint is stale, and following it ends on a far part of the route."""
    proj = hdmap.project(x, y, s_hint, window)
    if s_hint is not None and abs(proj.lateral) > REMATCH_LATERAL:
        proj = hdmap.project(x, y)
    return proj


class GpsPathClient:
    """What both GPS trackers do first each cycle: the pose from GNSS and IMU, its station on the
    HD map (followed from the last one), and the map's 30 waypoints ahead of it."""

    def __init__(self, hdmap, lever_x: float, utm_zone: int, params: LocalizationParams | None = None,
                 rear_slip_gain: float = 0.0):
        self.hdmap = hdmap
        self.lever_x = lever_x
        self.utm_zone = utm_zone
        self.params = params = params or LocalizationParams()
        self.pose_source = None  # a callable obs -> Pose instead of the GNSS pose (the hybrid's dead reckoning)
        self.heading = None if params.heading is None else HeadingBias(lever_x, rear_slip_gain, utm_zone,
                                                                        params.heading)
        self.reset()

    def reset(self, station: float | None = None) -> None:
        """Forget the map match (or keep ``station`` [m] as the one to follow from). A fresh start
        (no station) forgets what the RTK track taught of the IMU's bias too; a restart under way
        (the hybrid's bumpless switch, which keeps the station) keeps it: the IMU is the same."""
        self.s: float | None = station  # [m] the station last matched
        if station is None and self.heading is not None:
            self.heading.reset()

    def locate(self, obs: Observation):
        """(pose, rows, lo): the map's 30 waypoints ahead are rows[lo : lo + 30] (UTM, see
        ``HDMap.waypoints``); raises ObservationError or PathError."""
        src, heading = self.pose_source, self.heading
        if heading is not None:
            hd = self.hdmap
            heading.update(obs, float(hd.bank[hd.index(self.s)]) if self.s is not None else 0.0)
        if src is None:
            pose = gnss_pose(obs, self.lever_x, self.utm_zone, self.params, heading.bias if heading else 0.0)
        else:
            pose = src(obs)
        s = follow(self.hdmap, pose.x, pose.y, self.s, 4.0 if self.s is not None else 8.0).s
        self.s = s
        return (pose, *self.hdmap.waypoints(s, N_WAYPOINTS))


class MapFollower:
    """What a GPS tracker adds to its path-agnostic algorithm: the map match (``client``), kept
    or forgotten on ``reset``, and the station it last matched. Mixed in before the algorithm."""

    client: GpsPathClient

    def _follow(self, hdmap, vehicle, localization: LocalizationParams | None) -> None:
        """Set up the map match (before the algorithm's ``__init__``, which resets)."""
        self.client = GpsPathClient(hdmap, vehicle.gnss_x, hdmap.utm_zone, localization, vehicle.rear_slip_gain)

    def reset(self, steer: float = 0.0, station: float | None = None) -> None:
        """As ``Tracker.reset``; ``station`` [m]: keep following the map from there."""
        super().reset(steer)
        self.client.reset(station)

    @property
    def station(self) -> float | None:
        """[m] the station on the map the last command matched (None before the first)."""
        return self.client.s


@dataclass(frozen=True)
class DeadReckoningParams:
    """The error budget of dead reckoning (docs/observer.md says where each figure comes from)."""

    odometry_scale: float = 0.002  # [-] calibrated wheel odometry: 0.2 % of the distance driven (1 sigma)
    heading_sigma: float = math.radians(0.1)  # [rad] IMU yaw bias at start (HWT901B: 0.1 deg dynamic accuracy)
    bias_walk: float = math.radians(0.03)  # [rad / sqrt(s)] how fast that bias may wander
    fix_sigma: float = 0.02  # [m] RTK fixed (SPEC section 3: 1 cm + 1 ppm CEP)
    vision_sigma: float = 0.08  # [m] lateral offset of the vehicle in its lane from the vision path
    vision_gate: float = 3.0  # [sigma] a vision offset further from the pose than this is not believed
    vision_min_radius: float = 60.0  # [m] with a tighter curve in view (it bends the fits) no lane measurement ...
    vision_reach: float = 30.0  # [m] ... from the car to the top view's far edge (29.9 m)
    vision_near: float = 8.0  # [m] a lane line's fit is used only if it starts this close (nearest ground: 5.4 m)
    vision_width_tol: float = 0.3  # [m] two lines this far from the map's lane width apart are not both the ego lane's
    max_sigma: float = 0.3  # [m] beyond this uncertainty across the road ahead the pose is not trusted
    max_time: float = 90.0  # [s] since the last reliable fix
    ahead_time: float = 2.5  # [s] the road ahead whose turn makes the error along the road count across it
    ahead_min: float = 20.0  # [m]
    # faults (docs/faults.md): a fix is checked against the pose the filter expects, and the IMU's
    # yaw against the course of the RTK track
    fix_gate: float = 0.5  # [m] a fix further than this plus 4 sigma from the expected pose is not believed ...
    reanchor_after: float = 5.0  # [s] ... unless the refused fixes keep moving as the odometry says this long
    course_aiding: bool = False  # learn the IMU yaw bias from the course of the last second of RTK fixes
    course_window: float = 1.0  # [s] the chord of the RTK track whose direction is compared with the IMU yaw
    course_min_distance: float = 3.0  # [m] a shorter chord (slow driving) is not used
    course_walk: float = math.radians(0.3)  # [rad / sqrt(s)] how fast a faulty IMU's bias may move (drift)
    slip_error: float = 0.5  # [-] the share of the modelled rear-axle slip that may be wrong (a chord's error)
    bias_min: float = math.radians(0.5)  # [rad] a smaller bias is within the IMU's accuracy: left alone
    course_sigma: float = math.radians(0.3)  # [rad] one chord's course (overlapping chords: inflated)
    bias_outlier: float = 4.0  # [sigma] chord courses this far from the learned bias are a bias step ...
    bias_step_after: int = 5  # ... after this many in a row: the bias is learned afresh
    weak_fixes: bool = False  # an RTK fixed position with a poor HDOP still corrects the filter (weighted)
    weak_hdop: float = 3.0  # [-] from this HDOP on a fix is unreliable (paper Table 2) ...
    nominal_hdop: float = 0.8  # [-] ... and its error is ``fix_sigma`` times HDOP over this
    float_fixes: bool = False  # with ``weak_fixes``: an RTK float solution that has converged corrects it too ...
    float_sigma: float = 0.5  # [m] ... as a measurement this good on each axis (float: decimetres), times HDOP
    # over ``nominal_hdop`` ...
    float_window: float = 5.0  # [s] ... once its fixes have moved against the odometry over this long ...
    float_steady: float = 0.05  # [m/s] ... slower than this on each axis (converging or drifting, it moves) ...
    float_period: float = 1.0  # [s] ... one fix in this long (its errors are correlated over seconds)
    vision_walk: bool = False  # aided on the lane or by weak fixes, the bias walks at ``aided_walk`` ...
    aided_walk: float = math.radians(0.1)  # [rad / sqrt(s)] ... (a drifting gyro can be followed)
    slip_noise: bool = False  # the slip model's error (``slip_error``) is process noise across the course
    yaw_check: bool = False  # a jump of the IMU yaw that its own yaw rate did not see is a bias step (magnetometer)
    yaw_window: int = 5  # [cycles] the means of the yaw less the integrated rate compared before and after a jump
    yaw_step_min: float = math.radians(0.4)  # [rad] a smaller jump is within the yaw's noise (0.1 deg 1-sigma)
    # the receiver's Doppler course (RMC) without RTK: float, DGPS, single, a poor HDOP all still measure it
    doppler_course: bool = False  # without a reliable fix, learn the IMU yaw bias from the Doppler course ...
    doppler_sigma: float = 0.05  # [m/s] ... its velocity's error per axis at nominal HDOP (u-blox ZED-F9P class)
    doppler_min_speed: float = 3.0  # [m/s] ... above this speed (the course of a slow car is its noise) ...
    doppler_max_age: float = 2.5  # [s] ... measured at most this long ago (a delayed sentence: NMEA delays reach 2 s)
    doppler_speed_tol: float = 0.5  # [m/s] ... with its speed within this (plus 5 %) of the wheels' (not frozen)
    doppler_gate: float = 4.0  # [sigma] a course further from the filter's is an outlier ...
    doppler_step_after: int = 10  # ... and this many of one sign in a row a bias step: the bias is learned afresh
    doppler_walk: float = math.radians(0.1)  # [rad / sqrt(s)] with it, the bias walks this fast (its noise) ...
    doppler_drift_run: int = 8  # ... and at ``course_walk`` once this many courses in a row lie on one side (a drift)
    time_from_position: bool = False  # ``max_time`` counts from the last position measured (float, weak, lane)
    # the gyro against the yaw rate the steering gives: a drift of the gyro's rate (which the yaw integrates) shows
    # as their difference, with or without GNSS
    steer_rate: bool = False  # learn the gyro's rate bias from the yaw rate the steering gives (``YawModel``) ...
    steer_rate_window: float = 3.0  # [s] ... their difference averaged over this long (the gyro's noise) ...
    steer_rate_min_speed: float = 2.0  # [m/s] ... above this speed (the model's yaw rate of a crawl is its noise)
    steer_rate_min: float = math.radians(0.06)  # [rad/s] a smaller bias is the estimate's noise: not followed, ...
    steer_rate_angle: float = math.radians(0.025)  # [rad] ... nor one a road-wheel angle error this big would give
    # (v / (L + K v^2) times it: 0.16 deg/s at 80 km/h; the load transfer the model leaves out, on a bank)


def _signed_run(run: int, value: float) -> int:
    """How many values in a row, ``value`` included, lie on its side of zero (negative: below)."""
    sign = 1 if value > 0 else -1
    return run + sign if run * sign > 0 else sign


class DeadReckoning:
    """The rear-axle pose while GNSS is unreliable: a small extended Kalman filter on (x, y, IMU yaw
    bias). It moves with the rear axle's speed along the IMU yaw less the modelled slip, takes every
    reliable RTK fix (and learns the IMU's bias from them), and, without GNSS, the lane centre's
    lateral position ahead from a reliable vision path's lines, against the map seen from its pose
    (it bounds the error across the road, and the heading). ``Observation.speed`` is taken as the
    body's speed, as the simulator gives it; for a bus that gives the rear axle's, pass
    ``cg_to_rear=0``. While GPS is reliable the pose it gives is the GNSS pose of
    ``gnss_pose``, its heading less the IMU bias the RTK track shows where that is beyond the IMU's
    accuracy (an IMU fault); the filter keeps its estimate ready for the outage, and checks each
    fix against it (``plausible``)."""

    def __init__(self, hdmap, lever_x: float, utm_zone: int, rear_slip_gain: float = 0.0,
                 gnss: LocalizationParams | None = None, params: DeadReckoningParams | None = None,
                 cg_to_rear: float = 0.0, vehicle: VehicleParams | None = None):
        self.hdmap = hdmap
        self._yaw_model = YawModel(vehicle) if vehicle is not None else None  # ``steer_rate``: the car's yaw rate
        self.cg_to_rear = cg_to_rear  # [m] the wheel speed is the body's (its centre of gravity's)
        self.lever_x = lever_x
        self.utm_zone = utm_zone
        self.rear_slip_gain = rear_slip_gain  # [rad / (m/s^2)] rear-axle slip angle per lateral acceleration
        self.gnss = gnss or LocalizationParams()
        self.p = params or DeadReckoningParams()
        self.reset()

    def reset(self) -> None:
        self._v = 0.0
        self._fix: tuple[float, Pose] | None = None  # (time, GNSS pose) of the last update with a reliable fix
        self._fix_stamp: float | None = None  # measurement time of the last fix the filter took
        self.z: list[float] | None = None  # x [m], y [m], IMU yaw bias [rad]
        self.P = [[0.0] * 3 for _ in range(3)]  # its covariance (plain floats: 3 x 3 is faster than numpy)
        self.t = 0.0
        self.s: float | None = None
        self.last_fix_t = -math.inf
        self.source = "none"  # "gnss", "dead reckoning" or "none"
        self._lane_stamp = None
        # when a vision offset or a weak fix was last measured, gated out or not: while they come, the bias
        # walks faster (a drifting gyro), and if the gate shuts them out its growing uncertainty opens it again
        self._aided_t = -math.inf
        self._shift = [0.0, 0.0]  # [m] what the corrections moved the position by, all added up
        self._floats: deque = deque()  # (t, x, y) of the float fixes, less the odometry's position (for float_steady)
        self._float_t = -math.inf  # when a float fix last corrected the filter
        self._track: deque = deque()  # (t, x, y, slip, IMU course) at the fixes taken, for the course aiding
        self._bias_outliers = 0
        self._doppler_t = -math.inf  # when a Doppler course last corrected the bias
        self._positioned_t = -math.inf  # when a measurement of the position last corrected the filter
        self._doppler_stamp = self._doppler_at = None  # the last fix's stamp, and its position (a frozen output)
        self._doppler_outliers = 0  # in a row, signed
        self._doppler_run = 0  # the courses taken in a row on one side of the filter's (signed)
        self._recent: deque = deque()  # (IMU stamp, yaw, yaw rate, slip, rear speed, wheel speed) of the last cycles
        self.heading_bias, self.bias_var, self._bias_t = 0.0, self.p.heading_sigma**2, 0.0  # from the track
        self.yaw_steps = 0.0  # [rad] the IMU yaw's bias steps the yaw check found, all added up
        self._gyro: tuple[float, float, float] | None = None  # (stamp, yaw rate, integrated heading) last sample
        self._residuals: deque = deque()  # the IMU yaw less the integrated yaw rate over the last cycles
        self._jump_at: int | None = None  # where in them a jump was seen (it is confirmed ``yaw_window`` later)
        self._since_jump = 0.0  # [m] driven since the jump (the distance the pose moved on the stepped yaw)
        self.rejected_fixes = 0  # fixes that failed the plausibility check
        self._refused = None  # (t, x, y, since when, fix stamp) of the last refused fix
        self.rate_bias = 0.0  # [rad/s] the gyro's rate less the yaw rate the steering gives, measured
        self._rate_var, self._rate_w = 0.0, 0.0  # [rad^2/s^2] its samples' scatter about it, and their weight
        self._rate_last: tuple = (None, 0.0, 0.0, 0.0)  # (IMU stamp, time, road-wheel angle, it at the stamp) last
        self._drift = 0.0  # [rad/s] the drift followed in the last prediction
        if self._yaw_model is not None:
            self._yaw_model.reset()

    @property
    def sigma(self) -> float:
        """[m] the 1-sigma uncertainty that matters for tracking: across the road, plus the error along
        it times the sine of how far the road turns within the next few seconds (an error along the
        road becomes one across it in a curve)."""
        if self.z is None or self.s is None:
            return math.inf
        r = self.hdmap.route
        i = self.hdmap.index(self.s)
        ahead = max(self.p.ahead_min, self._v * self.p.ahead_time)
        turn = min(abs(wrap_angle(float(r.yaw[self.hdmap.index(self.s + ahead)]) - float(r.yaw[i]))), math.pi / 2)
        c, sn = math.cos(float(r.yaw[i])), math.sin(float(r.yaw[i]))
        P = self.P
        along = c * c * P[0][0] + 2.0 * c * sn * P[0][1] + sn * sn * P[1][1]
        across = sn * sn * P[0][0] - 2.0 * c * sn * P[0][1] + c * c * P[1][1]
        return math.sqrt(max(across + along * math.sin(turn) ** 2, 0.0))

    @property
    def trusted(self) -> bool:
        """GNSS, or dead reckoning within ``max_sigma`` and ``max_time`` of the last reliable fix (with
        ``time_from_position``, of the last position any measurement gave: a float or weak fix, the
        lane)."""
        if self.source == "gnss":
            return True
        since = self._positioned_t if self.p.time_from_position else self.last_fix_t
        return self.source == "dead reckoning" and self.sigma <= self.p.max_sigma and self.t - since <= self.p.max_time

    def update(self, obs: Observation, gps_ok: bool, lanes_ok: bool, fix: Pose | None = None) -> None:
        """Once a cycle: predict with the odometry and IMU, then correct with a reliable fix (``fix``:
        the GNSS pose of ``obs`` if already computed, with ``yaw_correction`` taken off its yaw), or
        without one with the lateral offset of a reliable vision path."""
        self._fix = None
        imu = obs.imu
        if not self._imu_fresh(obs) or not speed_ok(obs.speed):
            if self.source == "gnss":
                self.source = "dead reckoning"
            return
        if self.p.yaw_check:
            self._check_yaw(obs)
        if self.p.steer_rate:
            self._steer_rate(obs)
        if gps_ok and fix is None:
            try:
                fix = gnss_pose(obs, self.lever_x, self.utm_zone, self.gnss, self.yaw_correction)
            except ObservationError:
                fix = None
        if not gps_ok:
            fix = None
        if fix is not None and self.z is not None and obs.gnss.stamp == self._fix_stamp:
            self._fix, self.last_fix_t, self.source = (obs.t, fix), obs.t, "gnss"
            return  # the same fix as last cycle: the filter waits for the next one (10 Hz)
        slip = self._slip(obs)
        if self.z is not None:
            self._predict(obs, imu.yaw - slip, slip)
        if fix is not None:
            self._fix, self._fix_stamp = (obs.t, fix), obs.gnss.stamp
            r = self.p.fix_sigma**2
            if self.z is None:
                self.z, self.t, self._v = [fix.x, fix.y, self.yaw_steps], obs.t, self._rear_speed(obs)
                self._positioned_t = obs.t
                self.P = [[r, 0.0, 0.0], [0.0, r, 0.0], [0.0, 0.0, self.p.heading_sigma**2]]
            else:
                if (self.p.course_aiding and max(self._aided_t, self._doppler_t) > self.last_fix_t
                        and obs.t - self.last_fix_t >= self.p.course_window):
                    # back from an outage in which the lane or weak fixes bounded the pose: the course
                    # aiding goes on from the bias the filter followed (a gyro that drifted meanwhile),
                    # not from the one before the outage
                    self.heading_bias, self.bias_var, self._bias_t = self.z[2] - self.yaw_steps, self.P[2][2], obs.t
                    self._track.clear()
                self._correct_position(fix.x, fix.y, r)
                if self.p.course_aiding:
                    self._aid_course(obs.t, fix, imu.yaw - self.yaw_steps - slip, slip)
            self.last_fix_t, self.source = obs.t, "gnss"
            self.s = follow(self.hdmap, fix.x, fix.y, self.s).s
            return
        if self.z is None:
            return
        self.source = "dead reckoning"
        if self.p.weak_fixes and not gps_ok:
            self._weak_fix(obs)
        if self.p.doppler_course and not gps_ok:
            self._doppler(obs, slip)
        proj = follow(self.hdmap, self.z[0], self.z[1], self.s)
        self.s = proj.s
        lanes = obs.lanes
        if lanes_ok and lanes is not None and lanes.stamp != self._lane_stamp and self._straight_in_view(proj):
            measured = self._lane_measurement(obs, lanes, proj)
            if measured is None:
                return
            h, innovation = measured
            self._lane_stamp, self._aided_t = lanes.stamp, obs.t
            r = self.p.vision_sigma**2
            P = self.P
            hph = sum(h[i] * P[i][j] * h[j] for i in range(3) for j in range(3))
            if innovation * innovation <= self.p.vision_gate**2 * (hph + r):
                self._correct(h, innovation, r)

    def _rear_speed(self, obs: Observation) -> float:
        """[m/s] the rear axle's speed: the wheel speed is the body's, and turning at yaw rate r the
        body's centre moves faster than the rear axle by its lever: v_rear^2 = v^2 - (l_r r)^2 (0.7 %
        in a 12 m hairpin at 18 km/h, an error along the road that the turn carries across it)."""
        v = max(obs.speed, 0.0)
        lever = self.cg_to_rear * obs.imu.yaw_rate
        return math.sqrt(max(v * v - lever * lever, 0.0))

    def _slip(self, obs: Observation) -> float:
        """[rad] the rear axle's slip angle, modelled: the gain times the lateral force its tyres carry
        per mass, the centripetal acceleration v r less the pull of gravity down the road's bank (the
        map's, where the filter is); on a 4.7 deg bank that is 0.8 m/s^2, a 0.23 deg course error that
        the filter would otherwise learn as the IMU's bias and carry off the bank."""
        return rear_slip(self.rear_slip_gain, obs.speed, obs.imu.yaw_rate, self._bank())

    def _bank(self) -> float:
        """[rad] the road's bank where the filter is, from the map (0 before it is anywhere)."""
        return float(self.hdmap.bank[self.hdmap.index(self.s)]) if self.s is not None else 0.0

    def _steer_rate(self, obs: Observation) -> None:
        """The gyro's rate bias (``steer_rate``): the IMU's yaw rate less the one the car's
        single-track model gives for the measured road-wheel angle and wheel speed (``YawModel``),
        averaged over ``steer_rate_window``. A drifting gyro moves it by its drift, which the IMU's
        yaw integrates; in an outage with no lane to see nothing else measures that. Taken above
        ``steer_rate_min_speed``; the steering-angle sensor is taken as calibrated (an offset would
        read as a bias of v / L times it), and the model as the car's (docs/faults.md, steer_rate)."""
        imu, p, delta = obs.imu, self.p, obs.steer_angle
        model = self._yaw_model
        last, t0, delta0, at0 = self._rate_last
        if model is None or delta is None or imu.stamp == last:
            return
        if not abs(delta) <= model.vehicle.max_steer + 0.01:  # NaN, or beyond the stops: a faulty sensor
            self._rate_last = (None, 0.0, 0.0, 0.0)
            return
        # the angle when the gyro sampled (before now by its age), from the angle's rate over the last cycle
        at = delta + (delta - delta0) / (obs.t - t0) * (imu.stamp - obs.t) if last is not None and obs.t > t0 else delta
        self._rate_last = (imu.stamp, obs.t, delta, at)
        v = obs.speed
        a_lat = G * math.sin(self._bank())  # gravity down the bank
        if last is None or not 0.0 < imu.stamp - last <= 0.2 or v < p.steer_rate_min_speed or not model.started:
            model.start(at, max(v, p.steer_rate_min_speed), a_lat)  # a gap or a crawl: afresh
            return
        dt = imu.stamp - last
        r = model.advance(0.5 * (at + at0), v, a_lat, dt)
        w = min(dt / p.steer_rate_window, 1.0)
        residual = imu.yaw_rate - r
        self._rate_var += w * ((residual - self.rate_bias) ** 2 - self._rate_var)
        self._rate_w = w
        self.rate_bias += w * (residual - self.rate_bias)

    @property
    def drift(self) -> float:
        """[rad/s] the gyro's rate bias the steering shows, beyond its noise (0 without ``steer_rate``)."""
        model = self._yaw_model
        if model is None:
            return 0.0
        # the average's own standard error (from the samples' scatter about it): a noisy wheel speed in a tight
        # turn scatters the model's yaw rate by v delta / L times its noise, and the average with it
        scatter = 3.0 * math.sqrt(self._rate_var * self._rate_w / (2.0 - self._rate_w))
        noise = max(self.p.steer_rate_min, self.p.steer_rate_angle * model.gain(self._v), scatter)
        return self.rate_bias if abs(self.rate_bias) > noise else 0.0

    def _straight_in_view(self, proj) -> bool:
        """Whether the road from the car to the top view's far edge is straighter than
        ``vision_min_radius``: the lane fits span that stretch, and a curve in it bends them (by
        tenths of a metre near the car where a tight curve begins 20 m ahead)."""
        hd = self.hdmap
        kappa = hd.route.kappa[proj.index:hd.index(proj.s + self.p.vision_reach) + 1]
        return len(kappa) > 0 and float(np.abs(kappa).max()) <= 1.0 / self.p.vision_min_radius

    def _lane_measurement(self, obs: Observation, lanes, proj) -> tuple[tuple[float, float, float], float] | None:
        """The lane centre's lateral position in the vehicle frame where the camera saw the ego lane's
        lines nearest, against where the map puts it seen from the filter's pose: the scalar
        measurement's h (its gradient in x, y and the IMU bias: a point ahead moves with the heading)
        and innovation, or None.

        It is read inside the lines' fits, at the nearest distance both were seen (moved on by the
        frame's age along the road, but not turned: in a steady curve of radius R that reads
        (x^2 - (x - moved)^2) / 2R of offset, 3 cm on 100 m at 15 m/s and the camera's 0.04 s; a
        known bias, left as measured), not extrapolated to the car: a short straight fit of a line
        in a curve is off by x^2 / 2R at the car (0.25 m on a 165 m radius when the line is seen over
        5-13 m), and a line seen only from 20 m on (where paint resumes) would be metres off. So only
        lines whose fit starts within ``vision_near`` count; each gives the centre with the map's lane
        width, and two must be that width apart within ``vision_width_tol`` (else one of them is not
        the ego lane's line, and neither is believed). A lane measurement without per-line fits (a
        user's own detector) gives the path's offset at the car where both lines made it."""
        fits = getattr(lanes, "lanes", None)
        if not fits:
            if getattr(lanes, "source", "both") != "both" or lanes.offset_at_vehicle is None:
                return None
            return (-math.sin(proj.yaw), math.cos(proj.yaw), 0.0), -float(lanes.offset_at_vehicle) - proj.lateral
        width = float(self.hdmap.lane_width[proj.index])
        by_label = {getattr(f, "label", None): f for f in fits}
        seen = [f if (f is not None and f.present and f.span is not None and len(f.coefficients) == 4
                      and f.span[0] <= self.p.vision_near) else None
                for f in (by_label.get(LEFT_LINE), by_label.get(RIGHT_LINE))]  # the ego lane's two lines
        starts = [f.span[0] for f in seen if f is not None]
        if not starts:
            return None
        x_seen = max(max(starts), 0.0)
        left, right = (None if f is None else f.y_at(x_seen) for f in seen)
        if left is not None and right is not None:
            if abs(left - right - width) > self.p.vision_width_tol:
                return None
            measured = 0.5 * (left + right)
        else:
            measured = left - 0.5 * width if left is not None else right + 0.5 * width
        moved = max(obs.speed, 0.0) * max(obs.t - lanes.stamp, 0.0) if lanes.stamp is not None else 0.0
        x_now = x_seen - moved  # the frame was taken this far back: the point seen is now this far ahead
        heading = obs.imu.yaw - self.z[2]
        ahead, predicted = map_lateral_ahead(self.hdmap, self.hdmap.index(proj.s + x_now), self.z[0], self.z[1],
                                             heading, x_now)
        return (math.sin(heading), -math.cos(heading), ahead), measured - predicted

    def _doppler(self, obs: Observation, slip: float) -> None:
        """The receiver's course over ground (RMC), a measurement of the IMU's bias without RTK. It is
        the antenna's velocity direction from the Doppler shifts, which needs no carrier-phase fix:
        the rear axle's course turned by the antenna's lever times the yaw rate, all as they were at
        the fix's measurement time (the last ``doppler_max_age`` of cycles are kept: a delayed
        sentence is compared with the yaw of its time). The course is from true north (NMEA): it is
        turned into the map's grid once, here, with the meridian convergence gamma at the fix's
        latitude and longitude in the map's zone, ``yaw = 90 deg - course + gamma``
        (``geo.course_to_grid_yaw``). Its error is the velocity's, ``doppler_sigma`` times HDOP over
        nominal, over the speed, the slip model's, and the bias's walk over the fix's age. Not used:
        below ``doppler_min_speed``, older than ``doppler_max_age``, from a frozen output (the
        position of the fix before, to the digit), or with a speed that disagrees with the wheels'
        then; an outlier (``doppler_gate``) is refused, but ``doppler_step_after`` of one sign in a
        row are a bias step, learned afresh."""
        g, p, imu, recent = obs.gnss, self.p, obs.imu, self._recent
        recent.append((imu.stamp, imu.yaw, imu.yaw_rate, slip, self._rear_speed(obs), obs.speed))
        while recent[0][0] < imu.stamp - p.doppler_max_age - 0.2:
            recent.popleft()
        if (g is None or g.course is None or g.speed is None or g.stamp is None or g.stamp == self._doppler_stamp
                or not g.has_position or not math.isfinite(g.hdop)):
            return
        frozen, self._doppler_at = (g.lat, g.lon) == self._doppler_at, (g.lat, g.lon)
        then = next((c for c in reversed(recent) if c[0] <= g.stamp), None)  # the last cycle before the fix
        if frozen or then is None or g.stamp - then[0] > 0.1 or g.speed < p.doppler_min_speed:
            return
        stamp, yaw, yaw_rate, slip_then, v, wheel = then
        age = obs.t - g.stamp
        if age > p.doppler_max_age or abs(g.speed - wheel) > p.doppler_speed_tol + 0.05 * wheel:
            return
        self._doppler_stamp = g.stamp
        lateral = -v * math.sin(slip_then) + yaw_rate * self.lever_x  # the antenna's velocity across the body
        predicted = yaw + yaw_rate * (g.stamp - stamp) - self.z[2] + math.atan2(lateral, v * math.cos(slip_then))
        measured = course_to_grid_yaw(g.course, meridian_convergence(g.lat, g.lon, self.utm_zone))
        innovation = wrap_angle(measured - predicted)
        r = ((p.doppler_sigma * max(g.hdop, p.nominal_hdop) / p.nominal_hdop / g.speed) ** 2
             + (p.slip_error * slip_then) ** 2 + p.course_walk**2 * age)
        if innovation * innovation > p.doppler_gate**2 * (self.P[2][2] + r):
            self._doppler_outliers = _signed_run(self._doppler_outliers, innovation)
            if abs(self._doppler_outliers) < p.doppler_step_after:
                return
            self.P[2][2] += innovation * innovation  # a step: the bias is uncertain by as much again
        self._doppler_outliers = 0
        self._doppler_t = obs.t
        self._doppler_run = _signed_run(self._doppler_run, innovation)
        # the bias alone (a Schmidt update): how the past heading moved the position is not read from a
        # course, whose noise would walk the position through their covariance; positions correct that
        P = self.P
        gain = P[2][2] / (P[2][2] + r)
        self.z[2] -= gain * innovation
        P[0][2] = P[2][0] = (1.0 - gain) * P[0][2]
        P[1][2] = P[2][1] = (1.0 - gain) * P[1][2]
        P[2][2] = (1.0 - gain) ** 2 * P[2][2] + gain * gain * r

    def _weak_fix(self, obs: Observation) -> None:
        """An RTK fixed position unreliable only by its geometry (HDOP at or above ``weak_hdop``: the
        paper's limit, not good enough to steer on) is still a measurement for the filter, its error
        scaled by HDOP against the nominal one, and gated on both axes together at ``vision_gate``
        sigma each (a fix the plausibility check refused has a nominal HDOP and never comes here)."""
        g, p = obs.gnss, self.p
        if g is None or g.stamp is None or g.stamp == self._fix_stamp or not math.isfinite(g.hdop):
            return
        if g.quality == RTK_FLOAT and p.float_fixes:
            self._float_fix(obs)
            return
        self._floats.clear()
        if g.quality != RTK_FIXED or g.hdop < p.weak_hdop:
            return
        try:
            fix = gnss_pose(obs, self.lever_x, self.utm_zone, self.gnss, self.yaw_correction)
        except ObservationError:
            return
        self._fix_stamp, self._aided_t = g.stamp, obs.t
        self._position_measurement(fix, (p.fix_sigma * g.hdop / p.nominal_hdop) ** 2)

    def _float_fix(self, obs: Observation) -> None:
        """An RTK float fix (``float_fixes``): a measurement of ``float_sigma`` times HDOP over the
        nominal one, one a ``float_period``, once the float solution has converged: its fixes, less
        the odometry's position (the filter's, less what the corrections moved it by), have moved
        slower than ``float_steady`` on each axis over the last ``float_window`` (least-squares
        slopes). A solution still converging after an outage, or drifting (multipath under an
        obstructed sky), moves against the odometry; a converged one scatters about a fixed
        offset, the filter's own error."""
        g, p = obs.gnss, self.p
        self._fix_stamp = g.stamp
        try:
            fix = gnss_pose(obs, self.lever_x, self.utm_zone, self.gnss, self.yaw_correction)
        except ObservationError:
            return
        floats = self._floats
        floats.append((obs.t, fix.x - self.z[0] + self._shift[0], fix.y - self.z[1] + self._shift[1]))
        while floats[0][0] < obs.t - p.float_window - 1e-9:
            floats.popleft()
        if obs.t - floats[0][0] < 0.9 * p.float_window or obs.t - self._float_t < p.float_period:
            return
        if max(abs(v) for v in trends(floats)) > p.float_steady:
            return
        self._float_t, self._aided_t = obs.t, obs.t
        self._position_measurement(fix, (p.float_sigma * g.hdop / p.nominal_hdop) ** 2)

    def _position_measurement(self, fix: Pose, r: float) -> None:
        """A weak fix (variance ``r`` on each axis), gated on both axes together at ``vision_gate``
        sigma each."""
        dx, dy = fix.x - self.z[0], fix.y - self.z[1]
        if dx * dx / (self.P[0][0] + r) + dy * dy / (self.P[1][1] + r) <= 2.0 * self.p.vision_gate**2:
            self._correct_position(fix.x, fix.y, r)

    def _correct_position(self, x: float, y: float, r: float) -> None:
        """A measured position (x, y) [m] with variance r on each axis."""
        self._correct((1.0, 0.0, 0.0), x - self.z[0], r)
        self._correct((0.0, 1.0, 0.0), y - self.z[1], r)

    def plausible(self, obs: Observation, fix: Pose) -> bool:
        """Whether a fix agrees with the pose the filter expects now (within ``fix_gate`` plus 4 sigma
        of the filter's position): a multipath jump that keeps RTK fixed, or a frozen receiver
        output, does not. With nothing to compare (no estimate yet, or one not trusted) a fix is
        believed. Each refusal (a cycle's; a fix lasts two 20 Hz cycles) is counted in ``rejected_fixes``."""
        if self.z is None or not self.trusted or not self._imu_fresh(obs) or not speed_ok(obs.speed):
            return True
        expected = self._reckoned(obs)
        sigma = math.sqrt(max(self.P[0][0] + self.P[1][1], 0.0))
        if math.hypot(fix.x - expected.x, fix.y - expected.y) <= self.p.fix_gate + 4.0 * sigma:
            self._refused = None
            return True
        # refused; but fixes that keep moving as the odometry says for ``reanchor_after`` seconds are
        # believed (then dead reckoning is what went wrong): a frozen output never does, a jump ends first.
        # Judged from one new fix to the next, as a displacement along the heading (a frozen output
        # carried forward over its age would otherwise look as if it moved)
        last, stamp = self._refused, obs.gnss.stamp
        if last is not None and stamp == last[4]:
            self.rejected_fixes += 1
            return False
        self._refused = (obs.t, fix.x, fix.y, obs.t, stamp)
        if last is not None:
            t0, x0, y0, since, _ = last
            step = obs.speed * (obs.t - t0)  # at a crawl a frozen output would look as if it moved right
            dx, dy = fix.x - x0 - step * math.cos(fix.yaw), fix.y - y0 - step * math.sin(fix.yaw)
            if obs.speed > 2.0 and math.hypot(dx, dy) <= 0.1 + 0.05 * step:
                self._refused = (obs.t, fix.x, fix.y, since, stamp)
                if obs.t - since >= self.p.reanchor_after:
                    self._refused = None
                    return True
        self.rejected_fixes += 1
        return False

    def _aid_course(self, t: float, fix: Pose, course: float, slip: float) -> None:
        """The IMU yaw bias from the RTK track: the chord of the last ``course_window`` seconds of
        fixes against the mean course the IMU gives over it (its yaw less the rear axle's slip
        ``slip``; for a constant turn rate the two agree), filtered with the bias's random walk; a
        chord counts less the more slip it has (the slip model's error, ``slip_error`` of it). A
        run of chords far from the estimate is a bias step: it is then learned afresh. Kept apart
        from the filter's own bias state (which also absorbs the slip model's error) until it is
        beyond the IMU's accuracy (``bias_min``): then the filter takes it over."""
        track, p = self._track, self.p
        track.append((t, fix.x, fix.y, slip, course))
        while track and track[0][0] < t - p.course_window - 1e-6:
            track.popleft()
        t0, x0, y0 = track[0][:3]
        if math.hypot(fix.x - x0, fix.y - y0) < p.course_min_distance or t - t0 < 0.9 * p.course_window:
            return
        chord = math.atan2(fix.y - y0, fix.x - x0)
        worst_slip = max(abs(e[3]) for e in track)
        sin_sum = sum(math.sin(e[4]) for e in track)
        cos_sum = sum(math.cos(e[4]) for e in track)
        measured = wrap_angle(math.atan2(sin_sum, cos_sum) - chord)
        var = self.bias_var + p.course_walk**2 * max(t - self._bias_t, 0.0)
        self._bias_t = t
        innovation = wrap_angle(measured - self.heading_bias)
        r = (3.0 * p.course_sigma) ** 2 + (p.slip_error * worst_slip) ** 2  # overlapping chords: inflated
        if innovation * innovation > p.bias_outlier**2 * (var + r):
            self._bias_outliers += 1
            if self._bias_outliers < p.bias_step_after:
                self.bias_var = var
                return
            var = max(var, innovation * innovation)  # a step: learn it afresh
        self._bias_outliers = 0
        k = var / (var + r)
        self.heading_bias += k * innovation
        self.bias_var = (1.0 - k) * var
        if abs(self.heading_bias) > p.bias_min:  # a fault's bias: the filter predicts with it too
            self.z[2] = self.yaw_steps + self.heading_bias
            self.P[2][2] = max(self.P[2][2], self.bias_var)

    def _check_yaw(self, obs: Observation) -> None:
        """The IMU yaw against its own yaw rate (``yaw_check``): the yaw less the integrated rate is
        the yaw's bias plus noise, and a drifting gyro moves both alike, so only a step of the yaw
        itself (a magnetometer disturbed by steel nearby) makes it jump. A sample further than
        ``yaw_step_min`` from the mean of the ``yaw_window`` before it is a candidate; ``yaw_window``
        cycles later the means after and before it decide (the candidate itself in neither, so that
        a single spike is no step). A step found is added to ``yaw_steps``
        (taken off every heading from then on) and to the filter's bias, and the pose is moved back
        by what the stepped yaw carried it across its course since the jump."""
        imu, p, res = obs.imu, self.p, self._residuals
        g = self._gyro
        if g is not None and imu.stamp == g[0]:
            return
        if g is None or not 0.0 < imu.stamp - g[0] <= 0.2:  # a gap: start the integration afresh
            self._gyro, self._jump_at = (imu.stamp, imu.yaw_rate, imu.yaw), None
            res.clear()
            return
        heading = g[2] + 0.5 * (imu.yaw_rate + g[1]) * (imu.stamp - g[0])
        self._gyro = (imu.stamp, imu.yaw_rate, heading)
        res.append(wrap_angle(imu.yaw - heading))
        n = p.yaw_window
        if self._jump_at is not None:
            self._since_jump += max(obs.speed, 0.0) * (imu.stamp - g[0])
            k = self._jump_at
            if len(res) - k <= n:
                return
            before, after = list(res)[k - n:k], list(res)[k + 1:k + 1 + n]  # the jump's own sample in neither
            step = sum(after) / n - sum(before) / n
            self._jump_at = None
            if abs(step) > p.yaw_step_min:
                self.yaw_steps += step
                self._track.clear()  # its courses were taken on the stepped yaw
                if self.z is not None:
                    self.z[2] += step
                    c, sn = math.cos(imu.yaw - self.z[2]), math.sin(imu.yaw - self.z[2])
                    self.z[0] += self._since_jump * step * sn  # it moved along yaw + step: turned back
                    self.z[1] -= self._since_jump * step * c
                res.clear()
                self._gyro = (imu.stamp, imu.yaw_rate, imu.yaw)
                return
        while len(res) > 2 * n:
            res.popleft()
        if self._jump_at is None and len(res) > n:
            mean = sum(list(res)[-n - 1:-1]) / n
            if abs(res[-1] - mean) > p.yaw_step_min:
                self._jump_at, self._since_jump = len(res) - 1, 0.0

    @property
    def yaw_correction(self) -> float:
        """[rad] what the GNSS pose's heading takes off the IMU yaw: the yaw's bias steps the yaw
        check found, and the bias the RTK track shows when it is beyond the IMU's own accuracy
        (``bias_min``)."""
        aided = self.heading_bias if abs(self.heading_bias) > self.p.bias_min else 0.0
        return self.yaw_steps + aided

    def _imu_fresh(self, obs: Observation) -> bool:
        imu = obs.imu
        return (imu is not None and math.isfinite(imu.yaw) and math.isfinite(imu.yaw_rate)
                and obs.t - imu.stamp <= self.gnss.max_imu_age)

    def _predict(self, obs: Observation, course: float, slip: float = 0.0) -> None:
        """x += ds cos(c), y += ds sin(c) with c the rear axle's course (IMU yaw less its modelled
        slip ``slip``) less the bias, halfway through the step (in a tight curve the course turns by degrees
        between two fixes), ds from the mean wheel speed over the step; P = F P F^T + Q,
        Q: the odometry's error along the course and the slip model's (``slip_error`` of the slip)
        across it, so that a tight curve's slip error is not learned as the IMU's bias."""
        dt = max(obs.t - self.t, 0.0)
        v = self._rear_speed(obs)
        ds = 0.5 * (v + self._v) * dt
        self._v = v
        z, P = self.z, self.P
        drift, before = self.drift, self._drift
        self._drift = drift
        if self.source == "dead reckoning":  # the yaw integrates the gyro's rate bias; its average lags a change
            z[2] += drift * dt + self.p.steer_rate_window * (drift - before)  # of it by its window: added with it
        yaw = course - 0.5 * obs.imu.yaw_rate * dt - z[2]  # the course halfway through the step
        c, sn = math.cos(yaw), math.sin(yaw)
        z[0] += ds * c
        z[1] += ds * sn
        a, b = ds * sn, -ds * c  # d(x, y) / d(bias)
        q = (self.p.odometry_scale * ds) ** 2  # along the heading
        w = (self.p.slip_error * slip * ds) ** 2 if self.p.slip_noise else 0.0  # across it
        p02, p12, p22 = P[0][2], P[1][2], P[2][2]
        p00 = P[0][0] + 2.0 * a * p02 + a * a * p22 + c * c * q + sn * sn * w
        p01 = P[0][1] + a * p12 + b * p02 + a * b * p22 + c * sn * (q - w)
        p11 = P[1][1] + 2.0 * b * p12 + b * b * p22 + sn * sn * q + c * c * w
        p02, p12 = p02 + a * p22, p12 + b * p22
        walk = self.p.bias_walk
        if self.p.vision_walk and self.source == "dead reckoning" and obs.t - self._aided_t <= 0.5:
            walk = self.p.aided_walk  # the lane (or weak fixes) bound the pose: the bias may follow a drifting gyro
        if self.source == "dead reckoning" and obs.t - self._doppler_t <= 0.5:  # the Doppler course measures the bias:
            drifting = abs(self._doppler_run) >= self.p.doppler_drift_run  # ... and shows it moving away
            walk = self.p.course_walk if drifting else max(walk, self.p.doppler_walk)
        p22 += walk**2 * dt
        self.P = [[p00, p01, p02], [p01, p11, p12], [p02, p12, p22]]
        self.t = obs.t

    def _correct(self, h: tuple[float, float, float], innovation: float, r: float) -> None:
        """A scalar measurement h . z with variance r."""
        P = self.P
        ph = [P[i][0] * h[0] + P[i][1] * h[1] + P[i][2] * h[2] for i in range(3)]
        s = h[0] * ph[0] + h[1] * ph[1] + h[2] * ph[2] + r
        k = [v / s for v in ph]
        if h[0] or h[1]:
            self._positioned_t = self.t
        for i in range(3):
            self.z[i] += k[i] * innovation
        self._shift[0] += k[0] * innovation
        self._shift[1] += k[1] * innovation
        self.P = [[P[i][j] - k[i] * ph[j] for j in range(3)] for i in range(3)]

    def best_guess(self, obs: Observation) -> Pose:
        """The dead-reckoned pose now even when it is no longer trusted (a minimal-risk stop steers
        on it: the best estimate there is); ObservationError without any estimate."""
        if self.z is None:
            raise ObservationError("no pose: no reliable GNSS fix yet")
        return self._reckoned(obs)

    def pose(self, obs: Observation) -> Pose:
        """The pose now, for the GPS trackers; ObservationError when it is not trusted."""
        if self.source == "gnss":
            if self._fix is not None and self._fix[0] == obs.t:
                return self._fix[1]  # (the fix update took, with the same yaw correction)
            return gnss_pose(obs, self.lever_x, self.utm_zone, self.gnss, self.yaw_correction)
        if not self.trusted:
            if self.source == "none":
                raise ObservationError("no pose: no reliable GNSS fix yet")
            raise ObservationError(f"dead-reckoned pose not trusted ({self.sigma:.2f} m 1-sigma, "
                                   f"{obs.t - self.last_fix_t:.0f} s since the last reliable fix)")
        return self._reckoned(obs)

    def _reckoned(self, obs: Observation) -> Pose:
        imu = obs.imu
        if not self._imu_fresh(obs):
            raise ObservationError("no dead-reckoned pose: no fresh IMU sample")
        check_speed(obs.speed, "no dead-reckoned pose: ")
        dt = max(obs.t - self.t, 0.0)  # carried on to now along the corrected course
        heading = imu.yaw - self.z[2]  # the IMU yaw less its learned bias (what gnss_pose gives)
        course = heading - self._slip(obs)
        step = obs.speed * dt
        pose = Pose(self.z[0] + step * math.cos(course), self.z[1] + step * math.sin(course), heading, obs.speed)
        if not (math.isfinite(pose.x) and math.isfinite(pose.y) and math.isfinite(pose.yaw)):
            raise ObservationError("no dead-reckoned pose: it is not finite (a non-finite speed, yaw or yaw rate)")
        return pose

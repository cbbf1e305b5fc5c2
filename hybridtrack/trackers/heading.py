"""The IMU yaw's bias learned from the RTK track (beyond the paper: ``stanley-plus``'s localisation).

A bias b of the IMU yaw turns every heading a GPS tracker computes by b, and Stanley's cross-track
term balances it with a standing offset e = v b / k: with ``stanley-plus``'s k = 0.3/s, the
HWT901B's 0.1 deg (the simulated IMU's sigma at start) holds the car 6 cm off the path at 40 km/h,
where the paper's k = 1.5/s holds 1.3 cm. The RTK track measures b: over a window of RTK fixed
fixes (``window``, 2 s) the antenna's track is laid on the wheel odometry integrated along the IMU
yaw (the antenna's velocity in the body: the rear axle's speed turned by its modelled slip, plus the
lever arm times the yaw rate), and the rotation between the two tracks, in least squares, is one
measurement of b, exact on any shape of path. Its variance is the fixes' per-axis variance over
the RTK track's spread about its mean (20 fixes over 22 m at 40 km/h: 0.025 deg), plus the slip
model's share. A scalar Kalman filter with the bias's random walk weighs the windows, one after
the other without overlap; a window further from the estimate than ``gate`` sigma is refused (a
multipath jump that kept quality 4), and ``relearn`` of them in a row mean the bias stepped: it is
learned afresh from the last.

The wheel speed's scale error stretches the odometry's track without turning it, so it does not enter.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from hybridtrack.geo import fix_to_utm
from hybridtrack.units import G
from hybridtrack.vehicle.models import lateral_step, model_params

RTK_FIXED = 4  # GGA fix quality of an RTK fixed solution (sensors.nmea's, not imported: it loads pynmea2)
HDOP_LIMIT = 3.0  # [-] paper: "the normal operating standard of HDOP was set to 3 or less" (Table 2)


def rtk_fixed(fix, max_hdop: float = HDOP_LIMIT) -> bool:
    """The fix is RTK fixed with a position and a finite HDOP below ``max_hdop``."""
    return fix.quality == RTK_FIXED and math.isfinite(fix.hdop) and fix.hdop < max_hdop and fix.has_position


@dataclass(frozen=True)
class HeadingParams:
    window: float = 2.0  # [s] a window of fixes spans at least this long ...
    min_distance: float = 10.0  # [m] ... and this far from its first fix (slower, it waits) ...
    max_window: float = 6.0  # [s] ... but no longer than this (a car that stands still measures nothing)
    max_gap: float = 0.5  # [s] a longer gap between RTK fixed fixes, or in the IMU, starts the window afresh
    fix_sigma: float = 0.013  # [m] per axis, RTK fixed (SPEC section 3: CEP 1 cm + 1 ppm of a 5 km baseline)
    max_hdop: float = HDOP_LIMIT  # [-] a fix with this HDOP or more is unreliable (paper Table 2)
    prior: float = math.radians(0.1)  # [rad] the bias at start (HWT901B: 0.1 deg dynamic accuracy)
    walk: float = math.radians(0.03)  # [rad / sqrt(s)] how fast it wanders (DeadReckoningParams.bias_walk)
    slip_error: float = 0.25  # [-] the share of the modelled slip that may be wrong (calibrated tyres)
    gate: float = 4.0  # [sigma] a window further from the estimate is refused ...
    relearn: int = 3  # ... and this many refused in a row are a bias step: learned afresh

    def __post_init__(self):
        for name in ("window", "min_distance", "max_window", "max_gap", "fix_sigma", "max_hdop", "prior", "walk",
                     "slip_error", "gate"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"HeadingParams.{name} must be finite and >= 0, got {value}")
        if self.relearn < 1:
            raise ValueError(f"HeadingParams.relearn must be at least 1, got {self.relearn}")


HEADING = HeadingParams()


def rear_slip(gain: float, speed: float, yaw_rate: float, bank: float) -> float:
    """[rad] the rear axle's slip angle, modelled (linear tyres): ``gain`` [rad / (m/s^2)] times the
    lateral force its tyres carry per mass, the centripetal acceleration v r less the pull of
    gravity down the road's bank."""
    return gain * (speed * yaw_rate - G * math.sin(bank))


class HeadingBias:
    """The IMU yaw's bias [rad] (``bias``; subtract it from the yaw), from the RTK track and the
    wheel odometry, updated once a cycle with that cycle's observation (``update``)."""

    def __init__(self, lever_x: float, rear_slip_gain: float, utm_zone: int, params: HeadingParams | None = None):
        self.lever_x = lever_x  # [m] the antenna ahead of the rear axle
        self.utm_zone = utm_zone  # of the fixes that come without their UTM position (a replayed log)
        self.rear_slip_gain = rear_slip_gain  # [rad / (m/s^2)]
        self.p = params if params is not None else HEADING
        self.reset()

    def reset(self) -> None:
        self.bias = 0.0  # [rad]
        self.var = self.p.prior ** 2  # [rad^2]
        self.windows = 0  # windows taken into the estimate
        self.refused = 0  # windows refused (all of them)
        self._refused_run = 0
        self._bias_t: float | None = None  # [s] when the estimate was last carried on
        self._odo: deque = deque()  # (IMU stamp, x, y, slip) of the antenna's odometry track
        self._last: tuple[float, float, float, float] | None = None  # (stamp, yaw, yaw rate, speed) last sample
        self._ox = self._oy = 0.0
        self._track: list = []  # (stamp, x, y, odometry x, y, slip) of the RTK fixed fixes of this window
        self._fix_t: float | None = None  # [s] stamp of the last fix looked at
        self._pending = None  # a fix measured after the odometry's last IMU sample, taken once the IMU passes it

    def update(self, obs, bank: float = 0.0) -> None:
        """Take this cycle's IMU sample and wheel speed into the odometry and, with a new RTK fixed
        fix, close the window when it is long enough. ``bank`` [rad]: the road's, where the car is. Any
        value that is not finite starts the odometry afresh; nothing here raises."""
        imu, v = obs.imu, obs.speed
        if imu is None or not (math.isfinite(imu.stamp) and math.isfinite(imu.yaw) and math.isfinite(imu.yaw_rate)
                               and math.isfinite(v) and math.isfinite(bank)):
            self._restart()
            return
        last = self._last
        if last is None or imu.stamp > last[0]:
            if last is not None:
                if imu.stamp - last[0] > self.p.max_gap:
                    self._restart()
                else:
                    self._integrate(last, imu.stamp, imu.yaw, imu.yaw_rate, v, bank)
            self._last = (imu.stamp, imu.yaw, imu.yaw_rate, v)
            self._odo.append((imu.stamp, self._ox, self._oy, rear_slip(self.rear_slip_gain, v, imu.yaw_rate, bank)))
            while imu.stamp - self._odo[0][0] > self.p.max_window + 1.0:
                self._odo.popleft()
        pending = self._pending
        if pending is not None and (not self._odo or self._odo[-1][0] >= pending.stamp):
            self._pending = None  # the IMU has passed it (or restarted: then the odometry refuses it)
            self._take_fix(pending)
        fix = obs.gnss
        if fix is None or fix.stamp is None or fix.stamp == self._fix_t:
            return
        self._fix_t = fix.stamp
        odo = self._odo
        if odo and odo[-1][0] < fix.stamp <= odo[-1][0] + self.p.max_gap:
            # measured after the last IMU sample (a real stack's receiver and IMU are separate streams; a
            # fix may arrive before the IMU sample of its instant): laid on the odometry once it gets there
            if self._pending is not None:
                self._take_fix(self._pending)  # (it had to wait as well: taken as before, refused if uncovered)
            self._pending = fix
            return
        self._take_fix(fix)

    def _integrate(self, last, stamp: float, yaw: float, r: float, v: float, bank: float) -> None:
        """The antenna's odometry from the last sample to this one (their velocities averaged)."""
        dt = stamp - last[0]
        vx = vy = 0.0
        for yaw_k, r_k, v_k in ((last[1], last[2], last[3]), (yaw, r, v)):
            slip = rear_slip(self.rear_slip_gain, v_k, r_k, bank)
            fwd, side = v_k * math.cos(slip), -v_k * math.sin(slip) + r_k * self.lever_x  # body frame
            c, s = math.cos(yaw_k), math.sin(yaw_k)
            vx += c * fwd - s * side
            vy += s * fwd + c * side
        self._ox += 0.5 * vx * dt
        self._oy += 0.5 * vy * dt

    def _restart(self) -> None:
        self._last = None
        self._pending = None
        self._odo.clear()
        self._track.clear()

    def _odometry_at(self, t: float) -> tuple[float, float, float] | None:
        """(x, y, slip) of the odometry at time t, linearly between its samples; None outside them."""
        odo = self._odo
        if not odo or t < odo[0][0] or t > odo[-1][0]:
            return None
        for k in range(len(odo) - 1, 0, -1):
            t0, t1 = odo[k - 1][0], odo[k][0]
            if t0 <= t <= t1:
                w = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
                a, b = odo[k - 1], odo[k]
                return a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]), a[3] + w * (b[3] - a[3])
        return odo[0][1], odo[0][2], odo[0][3]

    def _take_fix(self, fix) -> None:
        p = self.p
        good = rtk_fixed(fix, p.max_hdop)
        utm = fix_to_utm(fix, self.utm_zone) if good else None
        good = good and math.isfinite(utm[0]) and math.isfinite(utm[1]) and math.isfinite(fix.stamp)
        odo = self._odometry_at(fix.stamp) if good else None
        track = self._track
        if odo is None:
            track.clear()
            return
        t = fix.stamp
        if track and (t - track[-1][0] > p.max_gap or t - track[0][0] > p.max_window):
            track.clear()
        track.append((t, float(utm[0]), float(utm[1]), *odo))
        if t - track[0][0] < p.window or math.hypot(utm[0] - track[0][1], utm[1] - track[0][2]) < p.min_distance:
            return
        self._learn(track)
        track.clear()

    def _learn(self, track: list) -> None:
        """One measurement of the bias from the fixes of one window: the rotation that lays the
        odometry's track (centred) on the RTK track (centred), in least squares; its variance is the
        fixes' per-axis variance over the RTK track's spread, plus the slip model's share."""
        p = self.p
        n = len(track)
        rx0, ry0, ox0, oy0 = (sum(row[k] for row in track) / n for k in (1, 2, 3, 4))
        cross = dot = spread = 0.0
        for _, rx, ry, ox, oy, _ in track:
            rx, ry, ox, oy = rx - rx0, ry - ry0, ox - ox0, oy - oy0
            cross += rx * oy - ry * ox
            dot += rx * ox + ry * oy
            spread += rx * rx + ry * ry
        if dot <= 0.5 * spread:  # the wheels and the fixes disagree on the way the car went: no measurement
            return
        z = math.atan2(cross, dot)
        slip = p.slip_error * sum(abs(row[5]) for row in track) / n
        noise = p.fix_sigma ** 2 / spread + slip * slip
        t = track[-1][0]
        if self._bias_t is not None:
            self.var += p.walk ** 2 * max(t - self._bias_t, 0.0)
        self._bias_t = t
        innovation = z - self.bias
        total = self.var + noise
        if innovation * innovation > p.gate ** 2 * total:
            self.refused += 1
            self._refused_run += 1
            if self._refused_run < p.relearn:
                return
            self.bias, self.var, self._refused_run = z, noise, 0  # a step of the bias: learned afresh
        else:
            self._refused_run = 0
            gain = self.var / total
            self.bias += gain * innovation
            self.var *= 1.0 - gain
        self.windows += 1


class YawModel:
    """The yaw rate the steering gives: the linear single-track model (CommonRoad's ``vehicle_dynamics_st``,
    the simulator's own equations, ``vehicle.models.lateral_step``, with the vehicle's parameters and
    no load transfer) driven by the measured road-wheel angle,
    the wheel speed and gravity down the road's bank, integrated in steps of at most ``step``
    (explicit Euler; the fastest lateral mode, (C_f + C_r) / (m v), is 75/s at 2 m/s). Its yaw rate
    follows the car's through a transient, where the steady state's v delta / (L + K v^2) leads it by
    tenths of a deg/s in a roundabout: more than a gyro's drift."""

    def __init__(self, vehicle, step: float = 0.005):
        self.vehicle, self.step = vehicle, step
        self._p = model_params(vehicle)
        self._k = vehicle.understeer_gradient
        self.reset()

    def reset(self) -> None:
        self.beta = self.r = 0.0  # [rad] body slip, [rad/s] yaw rate
        self.started = False

    def gain(self, v: float) -> float:
        """[1/s] the steady-state yaw rate per road-wheel angle at speed v [m/s]: v / (L + K v^2)."""
        return v / (self.vehicle.wheelbase + self._k * v * v)

    def start(self, delta: float, v: float, a_lat: float) -> None:
        """From the steady state of (delta, v, a_lat)."""
        p = self.vehicle
        self.r = self.gain(v) * (delta + self._k * a_lat)
        self.beta = p.cg_to_rear * self.r / v - (v * self.r - a_lat) / (p.friction * G * p.cornering_rear)
        self.started = True

    def advance(self, delta: float, v: float, a_lat: float, dt: float) -> float:
        """[rad/s] the yaw rate after ``dt`` [s] at road-wheel angle delta [rad], speed v [m/s] (> 0)."""
        n = max(1, math.ceil(dt / self.step))
        self.beta, self.r = lateral_step(self.beta, self.r, delta, v, a_lat, dt, n, self._p)
        return self.r

"""The steering actuator as it really responds: its rate limit and its dead time, estimated from
the measured road-wheel angle; the speed cap each calls for; and where the car will be when a
command takes effect.

An electric power steering that overheats derates (faults ``actuator_rate``): the commanded
angle is reached at a fraction of the nominal rate. A tracker then steers as before, but a swing
between two arcs (a roundabout's entry: 20 deg) that takes 0.7 s at the nominal 0.5 rad/s takes
1.4-2.3 s at 30-50 % of it, and at the same speed the car covers 6-10 m instead of 3 before the
wheels are where the road needs them. A longer dead time (faults ``actuator_delay``: a loaded bus,
a steering ECU in a degraded mode) is worse at speed: at 27 m/s, 0.2 s more than the nominal
0.05 s let pp-vision's weave grow until the car left its lane, and Stanley, whose gains assume the
nominal delay, swung wider still. The observation carries the measured road-wheel angle (the
steering-angle sensor on the vehicle bus, ``Observation.steer_angle``); against the commands sent
it shows both:

- **Where the rate shows.** The actuator is a dead time, then a first-order lag with a rate limit
  (vehicle/actuator.py). While the command in force (sent a dead time ago) is more than
  ``demand`` from the measured angle, the lag asks for more than the nominal limit (4 deg / 0.08 s
  = 0.87 rad/s against 0.5), so the angle moves at the limit itself. Only then is the rate
  compared: smaller steps never reach the limit, whatever it is.
- **Derated**, when it moves toward the command at less than ``derated`` of the nominal limit in
  ``cycles`` such cycles in a row (cycles that do not reach the limit are skipped); the estimate
  is the rate seen last, at least 5 % of the nominal. It stays until a cycle of the same kind
  shows the nominal rate again (the actuator cannot be tested between swings). A cycle counts
  only if one command was in force over all of it and the nominal actuator would still be at its
  limit at its end, whatever the control rate and dead time.
- **The dead time.** Each cycle, the actuator's model with the nominal dead time and with each of
  ``delays`` longer ones predicts the angle from the last one measured and the commands sent; the
  squared errors are averaged over ``delay_window``. Where the dead times tried disagreed enough
  (``delay_evidence``: a steady command tells none from another) and a longer one explains the
  angle with less than ``delay_share`` of the nominal's error, it is the dead time now; it stays
  until the nominal one explains the angle better again.
- **Where the car will be** (``motion``). With a longer dead time, the trackers in control steer
  from the pose the car reaches by the time their command takes effect: the wheels follow the
  commands already sent, the car the kinematic single-track at the measured speed, plus the
  measured yaw rate's slow excess over that model (a bank). This is a Smith predictor: it takes
  the dead time out of the loop. Carrying the pose on with the measured yaw rate instead closes a
  fast loop of its own through that rate (Stanley then swung at 1.5 Hz and left the lane).
- **The speed cap.** With a longer dead time, the speed is capped to the one that covers
  ``reach`` in the dead time and lag (the nominal steering covers 3.6 m at 100 km/h): 21 m/s at
  0.3 s more, none to speak of up to 0.2 s, which the prediction takes out (a margin for what it
  may leave: a dead time beyond the longest tried; on 110 tuning runs with a dead-time fault at
  speed, 6 m, i.e. 18 m/s at 0.2 s, changed no outcome and made the worst cross-track error worse,
  1.02 against 0.77 m, as pp-vision holds an offset in a banked curve below its design speed).
  With a derated rate: the route's kinematic steering atan(L kappa) changes by
  ``need`` [rad/m] over each ``swing`` metres; at speed v the wheels must turn at v times that.
  The speed there is capped to rate / need (never below ``floor``), and the cap is reached ahead
  of each such swing braking at ``brake``: the swing then takes the distance it takes at the
  nominal rate. Straight road needs no rate and is not capped. Without a fault found there is no
  cap and no prediction, so a drive without the fault is the same drive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridtrack.jit import jit
from hybridtrack.maps.geometry import SAMPLE_SPACING
from hybridtrack.maps.hdmap import HDMap
from hybridtrack.trackers.base import MAX_SPEED
from hybridtrack.vehicle.params import VehicleParams


@dataclass(frozen=True)
class ActuatorMonitorParams:
    demand: float = math.radians(4.0)  # [rad] a command this far from the angle saturates the nominal actuator
    derated: float = 0.8  # a rate below this share of the nominal limit ...
    cycles: int = 2  # ... in this many saturated cycles in a row is a derated actuator
    swing: float = 3.0  # [m] the kinematic steering's change over this distance is a swing to make
    brake: float = 2.0  # [m/s^2] the cap is reached ahead of a swing braking this hard (the car can 2.5)
    floor: float = 1.0  # [m/s] the cap never asks for less (a standstill is the minimal-risk stop's)
    delays: tuple[float, ...] = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3)  # [s] longer dead times tried against the nominal
    delay_window: float = 2.0  # [s] each dead time's prediction error is averaged over this time
    delay_share: float = 0.25  # a longer dead time is found where it explains the angle with this share of the
    # nominal's squared error ...
    delay_evidence: float = math.radians(0.1) ** 2 * 10.0  # [rad^2] ... and the dead times tried disagreed this much
    # in the window (a steady command tells no dead time from another)
    residual_window: float = 1.0  # [s] the measured yaw rate's excess over the model's is averaged over this time
    reach: float = 9.0  # [m] with a longer dead time the speed is capped to the one that covers this distance in
    # the dead time plus the lag (the nominal steering at 100 km/h covers 3.6 m)


HISTORY = 64  # commands kept: 3.2 s at 20 Hz, beyond the longest dead time tried at any control rate up to 100 Hz
STEP = 0.01  # [s] the actuator's model is integrated in steps of at most this
RESIDUAL_MAX = 0.2  # [rad/s] a bank or the tyres' slip explain no more of the yaw rate (beyond: a sensor fault)


class ActuatorMonitor:
    """The steering's rate limit from the measured angle, and the speed cap it calls for.

    Examples
    --------
    >>> from hybridtrack.maps.scenario import load_scenario
    >>> from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as car
    >>> monitor = ActuatorMonitor(car, load_scenario("roundabout").hdmap)
    >>> monitor.derated, monitor.cap(50.0, 4.0)  # nothing seen yet: the nominal rate, no cap
    (False, None)
    """

    def __init__(self, vehicle: VehicleParams, hdmap: HDMap, params: ActuatorMonitorParams | None = None):
        self.p = p = params if params is not None else ActuatorMonitorParams()
        self.nominal = vehicle.max_steer_rate
        self.dead_time = vehicle.steer_dead_time
        self.lag = vehicle.steer_lag
        self.max_steer = vehicle.max_steer
        self._wheelbase, self._k_us = vehicle.wheelbase, vehicle.understeer_gradient
        self._index = hdmap.index
        kin = np.arctan(vehicle.wheelbase * hdmap.route.kappa)
        n = max(1, round(p.swing / SAMPLE_SPACING))
        change = np.abs(kin[n:] - kin[:-n]) / (n * SAMPLE_SPACING) if len(kin) > n else np.zeros(1)
        # at each station, the steepest swing of the ones that start within ``swing`` metres before it
        pad = np.concatenate([np.zeros(n), change, np.zeros(len(kin) - len(change))])
        windows = np.lib.stride_tricks.sliding_window_view(pad, n + 1)
        self.need = windows.max(axis=1)[: len(kin)]  # [rad/m]
        self.reset()

    def reset(self) -> None:
        self.rate = self.nominal  # [rad/s] the estimate
        self._when = np.full(HISTORY, -np.inf)  # [s] when each of the last commands was sent, oldest first
        self._what = np.zeros(HISTORY)  # [rad] the commands, as the actuator clips them
        self._prev: tuple[float, float] | None = None  # (t, measured angle) of the last cycle
        self._low = 0
        self.extra = 0.0  # [s] the dead time found beyond the nominal
        self._errors = np.zeros(len(self.p.delays) + 1)  # each dead time's squared error, nominal first
        self._deads = self.dead_time + np.array([0.0, *self.p.delays])
        self._pred = np.zeros(len(self._deads))  # each one's prediction of this cycle's angle
        self._evidence = 0.0
        self._resid, self._resid_t = 0.0, None  # [rad/s] the measured yaw rate beyond the model's, and when

    @property
    def delayed(self) -> bool:
        return self.extra > 0.0

    @property
    def derated(self) -> bool:
        return self.rate < self.p.derated * self.nominal

    def _in_force(self, t: float) -> float | None:
        """The command the actuator's lag worked on at time t (sent a dead time before: the nominal
        plus the one found)."""
        cmd = _in_force(self._when, self._what, t - self.dead_time - self.extra)
        return None if math.isnan(cmd) else cmd

    def _learn_delay(self, t0: float, a0: float, t: float, angle: float) -> None:
        """Each dead time's one-cycle prediction of the angle against the one measured: the longer
        dead time that explains it far better than the nominal (``delay_share``), once they have
        disagreed enough (``delay_evidence``), is the dead time now."""
        p = self.p
        pred = self._pred
        _lag_runs(self._when, self._what, t0, a0, t, self._deads, self.lag, self.rate, pred)
        if np.isnan(pred).any():
            return
        decay = math.exp(-(t - t0) / p.delay_window)
        self._errors = self._errors * decay + (angle - pred) ** 2
        self._evidence = self._evidence * decay + float(pred.max() - pred.min()) ** 2
        if self._evidence < p.delay_evidence:
            return
        best = int(np.argmin(self._errors))
        found = best > 0 and self._errors[best] < p.delay_share * self._errors[0]
        self.extra = p.delays[best - 1] if found else 0.0

    def update(self, t: float, angle: float | None, sent: float, sent_at: float | None, own: bool = True) -> None:
        """One cycle: the measured road-wheel ``angle`` [rad] at t (None: no sensor, nothing
        learned), and the command ``sent`` at ``sent_at`` (the previous cycle's). ``own``: the
        commands are all that steered the car (False: another driver steers, at a rate of its own;
        its commands between cycles are unknown, so no dead time is learnt)."""
        if sent_at is not None and math.isfinite(sent):
            self._when[:-1], self._what[:-1] = self._when[1:], self._what[1:]
            self._when[-1], self._what[-1] = sent_at, min(max(sent, -self.max_steer), self.max_steer)
        if angle is None or not math.isfinite(angle):
            self._prev = None
            return
        prev, self._prev = self._prev, (t, angle)
        if prev is None or t <= prev[0]:
            return
        if own and t - prev[0] <= 0.5:  # [s] (a longer gap: no cycle to learn from)
            self._learn_delay(prev[0], prev[1], t, angle)
        cmd = self._in_force(prev[0])
        if cmd is None or self._in_force(t - 1e-3) != cmd:  # one command in force over the whole interval ...
            return
        gap, left = cmd - prev[1], cmd - angle
        if abs(gap) <= self.p.demand or left * gap <= 0.0 or abs(left) < self.nominal * self.lag:
            return  # ... and the nominal actuator at its limit from start to end (its lag asks for more)
        rate = (angle - prev[1]) / (t - prev[0]) * math.copysign(1.0, gap)  # toward the command
        if not math.isfinite(rate):
            return
        if rate >= self.p.derated * self.nominal:
            self._low, self.rate = 0, self.nominal
            return
        self._low += 1
        if self._low >= self.p.cycles:
            self.rate = max(rate, 0.05 * self.nominal)

    def motion(self, speed: float, yaw_rate: float | None = None) -> tuple[float, float, float]:
        """(dx [m], dy [m], dyaw [rad]) of the rear axle in the vehicle frame over the dead time found
        beyond the nominal, from the last cycle's measured angle on: the wheels follow the commands
        already sent (the actuator's model, in steps of at most 10 ms), the car the kinematic
        single-track with its understeer at ``speed``, plus what the measured ``yaw_rate`` showed
        beyond that model over the last ``residual_window`` (a bank, the tyres' slip). The trackers
        steer from that pose, as the car is there when their command takes effect (a Smith
        predictor: the measured yaw rate itself, fed forward over a long dead time, would close a
        fast loop of its own). Zeros without a longer dead time. Call once a cycle, after ``update``."""
        if self._prev is None or not math.isfinite(speed):
            return 0.0, 0.0, 0.0
        t, a = self._prev
        v = min(max(speed, 0.0), MAX_SPEED)
        gain = v / (self._wheelbase + self._k_us * v * v)  # yaw rate per road-wheel angle
        if yaw_rate is not None and math.isfinite(yaw_rate) and self._resid_t is not None and t > self._resid_t:
            w = min((t - self._resid_t) / self.p.residual_window, 1.0)
            excess = min(max(yaw_rate - gain * a, -RESIDUAL_MAX), RESIDUAL_MAX)
            self._resid += w * (excess - self._resid)
        self._resid_t = t
        if not self.delayed:
            return 0.0, 0.0, 0.0
        return _motion(self._when, self._what, t, a, self.dead_time + self.extra, self.extra, self.lag, self.rate,
                       gain, self._resid, v)

    def cap(self, station: float | None, speed: float) -> float | None:
        """[m/s] the speed to keep now: with a longer dead time found, the speed that covers ``reach``
        in the dead time and lag; with a derated rate, the one at which every swing ahead fits it,
        braking to each at ``brake``. None with neither, or where neither asks for a limit."""
        caps = [self.p.reach / (self.dead_time + self.extra + self.lag)] if self.delayed else []
        swing = self._swing_cap(station, speed)
        if swing is not None:
            caps.append(swing)
        return min(caps) if caps else None

    def _swing_cap(self, station: float | None, speed: float) -> float | None:
        """The derated rate's cap: None while the actuator is not derated, without a station, or
        where no swing lies ahead."""
        if not self.derated or station is None or not math.isfinite(station):
            return None
        p = self.p
        v = min(max(speed, 0.0), MAX_SPEED) if math.isfinite(speed) else MAX_SPEED
        reach = v * v / (2.0 * p.brake) + v + p.swing  # the swings that braking could still have to meet
        i0 = self._index(station)
        i1 = min(i0 + max(1, math.ceil(reach / SAMPLE_SPACING)), len(self.need))
        need = self.need[i0:i1]
        with np.errstate(divide="ignore"):
            there = np.maximum(self.rate / need, p.floor)  # inf where the road needs no turning
        d = np.arange(len(need)) * SAMPLE_SPACING
        cap = float(np.min(np.sqrt(there * there + 2.0 * p.brake * d)))
        return cap if math.isfinite(cap) else None


@jit
def _in_force(when, what, at):
    """The last command of ``what`` sent (``when``, ascending) at or before ``at``; NaN if none."""
    k = np.searchsorted(when, at + 1e-6, side="right") - 1
    return what[k] if k >= 0 and when[k] > -np.inf else np.nan


@jit
def _lag(a, cmd, lag, rate, h):
    """The angle ``a`` after ``h`` [s] of the actuator's lag toward ``cmd``, at most ``rate`` fast."""
    r = (cmd - a) / lag if lag > 0.0 else (cmd - a) / h
    return a + min(max(r, -rate), rate) * h


@jit
def _lag_run(when, what, t0, a0, t, dead, lag, rate):
    """The angle at t of the actuator that had ``a0`` at t0: the commands a dead time ``dead`` old,
    the lag and the rate limit, in steps of at most STEP; NaN where no command was in force."""
    n = max(1, math.ceil((t - t0) / STEP - 1e-9))
    h = (t - t0) / n
    a = a0
    for k in range(n):
        cmd = _in_force(when, what, t0 + k * h - dead)
        if np.isnan(cmd):
            return np.nan
        a = _lag(a, cmd, lag, rate, h)
    return a


@jit
def _lag_runs(when, what, t0, a0, t, deads, lag, rate, out):
    """``_lag_run`` for each dead time of ``deads``, into ``out``."""
    for i in range(deads.shape[0]):
        out[i] = _lag_run(when, what, t0, a0, t, deads[i], lag, rate)


@jit
def _motion(when, what, t, a, dead, horizon, lag, rate, gain, resid, v):
    """(dx, dy, dyaw) of the rear axle over ``horizon`` from t: the wheels from angle ``a`` on,
    following the commands ``dead`` old, the yaw rate ``gain`` times the angle plus ``resid``."""
    n = max(1, math.ceil(horizon / STEP - 1e-9))
    h = horizon / n
    x = y = yaw = 0.0
    for k in range(n):
        cmd = _in_force(when, what, t + k * h - dead)
        if not np.isnan(cmd):
            a = _lag(a, cmd, lag, rate, h)
        turn = (gain * a + resid) * h
        x += v * h * math.cos(yaw + 0.5 * turn)
        y += v * h * math.sin(yaw + 0.5 * turn)
        yaw += turn
    return x, y, yaw

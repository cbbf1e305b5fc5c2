"""The steering actuator as it really responds: its rate limit, estimated from the measured
road-wheel angle, and the speed cap that keeps the steering swings of the route ahead within it.

An electric power steering that overheats derates (faults ``actuator_rate``): the commanded
angle is reached at a fraction of the nominal rate. A tracker then steers as before, but a swing
between two arcs (a roundabout's entry: 20 deg) that takes 0.7 s at the nominal 0.5 rad/s takes
1.4-2.3 s at 30-50 % of it, and at the same speed the car covers 6-10 m instead of 3 before the
wheels are where the road needs them. The observation carries the measured road-wheel angle (the
steering-angle sensor on the vehicle bus, ``Observation.steer_angle``); against the commands sent
it shows the rate the actuator reaches:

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
  limit at its end, whatever the control rate and dead time. A longer dead time than the nominal
  (faults ``actuator_delay``) reads as a slow actuator too: the wheels start late, the speed is
  capped the same way, and the estimate is then not the rate.
- **The speed cap.** The route's kinematic steering atan(L kappa) changes by ``need``
  [rad/m] over each ``swing`` metres; at speed v the wheels must turn at v times that. With the
  rate estimated, the speed there is capped to rate / need (never below ``floor``), and the cap is
  reached ahead of each such swing braking at ``brake``: the swing then takes the distance it
  takes at the nominal rate. Straight road needs no rate and is not capped. Without a derating
  found there is no cap, so a drive without the fault is the same drive.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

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
        self._sent: deque[tuple[float, float]] = deque(maxlen=16)  # (when sent, command)
        self._prev: tuple[float, float] | None = None  # (t, measured angle) of the last cycle
        self._low = 0

    @property
    def derated(self) -> bool:
        return self.rate < self.p.derated * self.nominal

    def _in_force(self, t: float) -> float | None:
        """The command the actuator's lag worked on at time t (sent a dead time before)."""
        cmd = None
        for when, value in self._sent:
            if when <= t - self.dead_time + 1e-6:
                cmd = value
            else:
                break
        return cmd

    def update(self, t: float, angle: float | None, sent: float, sent_at: float | None) -> None:
        """One cycle: the measured road-wheel ``angle`` [rad] at t (None: no sensor, nothing
        learned), and the command ``sent`` at ``sent_at`` (the previous cycle's)."""
        if sent_at is not None and math.isfinite(sent):
            self._sent.append((sent_at, min(max(sent, -self.max_steer), self.max_steer)))  # as the actuator clips it
        if angle is None or not math.isfinite(angle):
            self._prev = None
            return
        prev, self._prev = self._prev, (t, angle)
        if prev is None or t <= prev[0]:
            return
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

    def cap(self, station: float | None, speed: float) -> float | None:
        """[m/s] the speed to keep now so that every swing ahead fits the rate estimated, braking
        to each at ``brake``; None while the actuator is not derated, without a station, or where no
        swing lies ahead."""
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

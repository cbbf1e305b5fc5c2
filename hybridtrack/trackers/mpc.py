"""``mpc-gps``: a lateral model predictive controller on the GPS path, the kind of lateral
controller Autoware drives with by default (its ``mpc_lateral_controller``: a kinematic bicycle
with first-order steering lag, a small QP solved by OSQP every cycle).

Model (path frame, at the rear axle, speed v held over the horizon): the state is
x = (e_y, e_psi, delta), the lateral offset from the map's route (+ left), the heading error and
the road-wheel angle; the input u is the commanded road-wheel angle:

    e_y'   = v e_psi - g_r v^3 kappa          (the rear axle's course lies g_r a_y outside its yaw)
    e_psi' = b delta - v kappa,   b = v / (L + K_us v^2)   (the single track's yaw-rate gain)
    delta' = (u - delta) / tau                 (the steering's first-order lag)

discretised exactly (zero-order hold, closed form) with step h; kappa is the map's curvature where
the car will be at each step. The steering's dead time T_d is covered by predicting the state over
it with the commands already sent. The steady state on a curve is delta_ref = (L + K_us v^2) kappa
and psi_ref = g_r v^2 kappa.

Cost over N steps (Autoware's terms: lateral error, heading error times speed, steering against
its reference, lateral jerk), with a weight ``terminal`` times larger on the last state:

    J = sum_k q_y e_y,k^2 + q_psi v^2 (e_psi,k - psi_ref,k)^2 + q_u (u_k - delta_ref,k)^2
            + (r_rate + r_jerk (v^2 / L)^2) ((u_k - u_k-1) / h)^2

subject to |u_k| <= delta_max and |u_k - u_k-1| <= delta_rate_max h (u_-1: the command sent last
cycle, whoever sent it). The states are condensed out, leaving a dense QP in N inputs, solved by
OSQP, warm-started from the previous plan shifted by one step. Where OSQP does not solve it (any
status but solved, or its time limit), the command is the previous plan shifted to now, or, before
there is one or once it has run out (one horizon after it was made), the feedforward delta_ref,
with the reason in the command's ``reason``; the next solve starts cold. A map path
shorter than the horizon keeps its last curvature beyond its end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise
from typing import TYPE_CHECKING

import numpy as np

from hybridtrack.errors import HybridtrackError, MapError, ObservationError
from hybridtrack.jit import jit
from hybridtrack.trackers.base import Observation, SteeringCommand, require_map
from hybridtrack.trackers.localization import LocalizationParams, MapFollower
from hybridtrack.units import wrap_angle
from hybridtrack.vehicle.params import VehicleParams

if TYPE_CHECKING:
    from hybridtrack.maps.hdmap import HDMap


@dataclass(frozen=True)
class MpcParams:
    rate_hz: float = 20.0  # [Hz] the pose is carried on between fixes (as stanley-plus)
    step: float = 0.1  # [s] h, the horizon's step
    horizon: int = 25  # N steps: 2.5 s
    q_y: float = 10.0  # [1/m^2] lateral error
    q_psi: float = 1.0  # [s^2/m^2] heading error times speed (a lateral velocity)
    q_u: float = 1.0  # [1/rad^2] steering against the steady state of the map's curvature
    r_rate: float = 0.01  # [s^2/rad^2] steering rate
    r_jerk: float = 0.003  # [s^6/m^2] lateral jerk, (v^2 / L) du/dt
    terminal: float = 5.0  # [-] the last step's state weights times this
    min_speed: float = 1.0  # [m/s] the model's speed floor (at a standstill steering moves nothing)
    max_iter: int = 200  # OSQP's iteration limit
    time_limit: float = 0.0  # [s] OSQP's wall-clock limit (then the previous plan); 0: none, as in simulation,
    # where a run must repeat exactly: a solve preempted by the scheduler on a loaded machine would hit it
    eps: float = 1e-5  # OSQP's absolute and relative tolerance


MPC = MpcParams()


def discretise(v: float, b: float, tau: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, B): x(t + h) = Phi x(t) + B u for the model above with u held over h (closed form of
    the matrix exponential: the lag's exp(-h / tau) integrated twice)."""
    a = 1.0 / tau
    phi = math.exp(-a * h)
    one = (1.0 - phi) / a  # int_0^h exp(-a s) ds
    two = h / a - one / a  # int_0^h int_0^s exp(-a r) dr ds
    Phi = np.array([[1.0, v * h, v * b * two], [0.0, 1.0, b * one], [0.0, 0.0, phi]])
    B = np.array([v * b * (0.5 * h * h - two), b * (h - one), 1.0 - phi])
    return Phi, B


def drift(v: float, kappa: np.ndarray, slip: float, h: float) -> np.ndarray:
    """(len(kappa), 3): what the road's curvature adds to the state over one step of h."""
    out = np.zeros((len(kappa), 3))
    out[:, 0] = -v * kappa * (slip * v * v * h + 0.5 * v * h * h)
    out[:, 1] = -v * kappa * h
    return out


@jit
def _condense(Phi, B, w, x0, wy, wpsi, qu, rr, u_prev, d_ref, psi_ref, P, q):
    """The QP in the inputs alone: the upper triangle of P (N, N) and q (N,) of
    0.5 u'Pu + q'u (both halved, which leaves the minimiser), the states condensed out."""
    n = P.shape[0]
    pb = np.zeros((n, 3))  # pb[m] = Phi^m B: the effect of an input m steps later
    pb[0] = B
    for m in range(1, n):
        for r in range(3):
            pb[m, r] = Phi[r, 0] * pb[m - 1, 0] + Phi[r, 1] * pb[m - 1, 1] + Phi[r, 2] * pb[m - 1, 2]
    P[:, :] = 0.0
    q[:] = 0.0
    f0, f1, f2 = x0[0], x0[1], x0[2]  # the free response: no input
    for k in range(n):
        g0 = Phi[0, 0] * f0 + Phi[0, 1] * f1 + Phi[0, 2] * f2 + w[k, 0]
        g1 = Phi[1, 0] * f0 + Phi[1, 1] * f1 + Phi[1, 2] * f2 + w[k, 1]
        g2 = Phi[2, 0] * f0 + Phi[2, 1] * f1 + Phi[2, 2] * f2 + w[k, 2]
        f0, f1, f2 = g0, g1, g2
        cy, cpsi = wy[k] * f0, wpsi[k] * (f1 - psi_ref[k])
        for i in range(k + 1):  # x_{k+1} = free + sum_{i <= k} pb[k - i] u_i
            ai0, ai1 = pb[k - i, 0], pb[k - i, 1]
            q[i] += ai0 * cy + ai1 * cpsi
            for j in range(i, k + 1):
                P[i, j] += wy[k] * ai0 * pb[k - j, 0] + wpsi[k] * ai1 * pb[k - j, 1]
    for j in range(n):
        P[j, j] += qu + rr
        q[j] -= qu * d_ref[j]
        if j > 0:
            P[j - 1, j - 1] += rr
            P[j - 1, j] -= rr
    q[0] -= rr * u_prev


class MpcGps(MapFollower):
    """``mpc-gps``: the lateral MPC on the HD map's route, located with GNSS and IMU (the same map
    match and pose as ``stanley-gps``).

    Examples
    --------
    >>> from hybridtrack.maps.scenario import load_scenario
    >>> from hybridtrack.vehicle import IONIQ_ELECTRIC_2020
    >>> road = load_scenario("slight_curve")
    >>> MpcGps(IONIQ_ELECTRIC_2020, road.hdmap).rate_hz
    20.0
    """

    name = "mpc-gps"
    needs = frozenset({"gnss", "imu"})

    def __init__(self, vehicle: VehicleParams, hdmap: HDMap, params: MpcParams | None = None,
                 localization: LocalizationParams | None = None):
        import osqp
        import scipy.sparse as sp

        hdmap = require_map(hdmap, self.name)
        if not np.all(np.isfinite(hdmap.route.kappa)):
            raise MapError(f"{self.name}: the map's curvature is not finite everywhere")
        self.p = p = params if params is not None else MPC
        if not (p.horizon >= 2 and p.step > 0.0 and p.rate_hz > 0.0):
            raise HybridtrackError(f"{self.name}: horizon must be at least 2 steps and step, rate_hz positive, "
                                   f"got {p.horizon}, {p.step}, {p.rate_hz}")
        for what, value in (("max_steer_rate", vehicle.max_steer_rate), ("steer_lag", vehicle.steer_lag),
                            ("steer_dead_time", vehicle.steer_dead_time)):
            if not (math.isfinite(value) and value >= 0.0) or (what == "max_steer_rate" and value == 0.0):
                raise HybridtrackError(f"{self.name}: the vehicle's {what} must be a finite time or rate "
                                       f"(max_steer_rate above 0), got {value}")  # OSQP would keep stale data
        self._follow(hdmap, vehicle, localization)
        self.vehicle, self.hdmap, self.rate_hz = vehicle, hdmap, p.rate_hz
        n = p.horizon
        self._tau = max(vehicle.steer_lag, 1e-3)
        self._P = np.zeros((n, n))
        self._q = np.zeros(n)
        self._cols, self._rows = np.tril_indices(n)  # P's upper triangle in column-major (CSC) order
        diff = sp.eye(n, format="csc") - sp.eye(n, k=-1, format="csc")
        A = sp.vstack([sp.eye(n, format="csc"), diff], format="csc")  # the angles, then their steps
        dmax = vehicle.max_steer_rate * p.step
        self._hi = np.concatenate([np.full(n, vehicle.max_steer), np.full(n, dmax)])  # row n: u_0 itself
        self._solver = osqp.OSQP()
        P0 = sp.csc_matrix((np.ones(len(self._rows)), (self._rows, self._cols)), shape=(n, n))
        self._solver.setup(P0, np.zeros(n), A, *self._bounds(0.0), verbose=False, warm_starting=True,
                           polishing=False, max_iter=p.max_iter, eps_abs=p.eps, eps_rel=p.eps,
                           time_limit=p.time_limit if p.time_limit > 0.0 else 1e10, check_termination=5)
        self.last_solve: tuple[str, float, int] = ("", 0.0, 0)  # OSQP's status, run time [s] and iterations
        self.reset()

    def _bounds(self, u_prev: float) -> tuple[np.ndarray, np.ndarray]:
        """(l, u) of the constraints: the angle limits, the first step from the command sent last."""
        n = self.p.horizon
        hi = self._hi.copy()
        lo = -hi
        lo[n] += u_prev
        hi[n] += u_prev
        return lo, hi

    def reset(self, steer: float = 0.0, station: float | None = None) -> None:
        self._delta = float(steer)  # [rad] the road-wheel angle the model expects now
        self._sent: list[tuple[float, float]] = []  # (time, command) of the commands sent, for the dead time
        self._t: float | None = None
        self._plan: np.ndarray | None = None
        self._plan_t = 0.0
        self._cold()
        self.client.reset(station)

    def _cold(self) -> None:
        """The next solve starts from zero (OSQP keeps its duals between solves: after a failure
        they may be far off, or not finite)."""
        n = self.p.horizon
        self._solver.warm_start(x=np.zeros(n), y=np.zeros(2 * n))

    def _wheel(self, t0: float, t1: float, delta: float) -> float:
        """The road-wheel angle at t1 from ``delta`` at t0, through the dead time, lag and rate limit,
        driven by the commands sent."""
        veh = self.vehicle
        td = veh.steer_dead_time
        cuts = sorted({t0, t1, *(ts + td for ts, _ in self._sent if t0 < ts + td < t1)})
        for a, b in pairwise(cuts):
            u = self._applied(a, td, delta)
            target = u + (delta - u) * math.exp(-(b - a) / self._tau)
            step = veh.max_steer_rate * (b - a)
            delta = min(max(target, delta - step), delta + step)
        return delta

    def _applied(self, t: float, td: float, default: float) -> float:
        u = default
        for ts, c in self._sent:  # in time order
            if ts + td <= t + 1e-9:
                u = c
        return u

    def command(self, obs: Observation) -> SteeringCommand:
        pose, _, _ = self.client.locate(obs)
        p, veh, hd = self.p, self.vehicle, self.hdmap
        u_prev = min(max(float(obs.last_steer), -veh.max_steer), veh.max_steer)
        if not math.isfinite(u_prev):
            u_prev = self._delta
        t = float(obs.t)
        if not (math.isfinite(t) and math.isfinite(pose.x) and math.isfinite(pose.y) and math.isfinite(pose.yaw)
                and math.isfinite(pose.v)):
            raise ObservationError(f"{self.name}: time and pose must be finite, got t={t}, pose={tuple(pose)}")
        if self._t is not None and t < self._t:  # time went back (a new log, a user's loop restarted)
            self._t, self._sent, self._plan = None, [], None
        if self._t is not None:
            self._sent.append((self._t, u_prev))  # what was sent last cycle, whoever sent it
            self._delta = self._wheel(self._t, t, self._delta)
        td = veh.steer_dead_time
        live = [k for k, (ts, _) in enumerate(self._sent) if ts + td <= t + 1e-9]
        self._sent = self._sent[live[-1] if live else 0:]  # the one in effect now and those still to come
        self._t = t
        s = self.client.s
        r = hd.route
        i = hd.index(s)
        c, sn = math.cos(r.yaw[i]), math.sin(r.yaw[i])
        ey = -(pose.x - r.x[i]) * sn + (pose.y - r.y[i]) * c
        epsi = wrap_angle(pose.yaw - r.yaw[i])
        v = max(pose.v, p.min_speed)
        L, K, slip = veh.wheelbase, veh.understeer_gradient, veh.rear_slip_gain
        b = v / (L + K * v * v)
        # the state when this command takes effect: the dead time driven by the commands sent
        x0 = np.array([ey, epsi, self._delta])
        if td > 0.0:
            k0 = float(r.kappa[i])
            Phi, B = discretise(v, b, self._tau, td)
            x0 = Phi @ x0 + B * self._applied(t, td, u_prev) + drift(v, np.array([k0]), slip, td)[0]
        n, h = p.horizon, p.step
        stations = s + v * (td + h * np.arange(1, n + 1))
        kappa = r.kappa[hd.indices(stations)]
        Phi, B = discretise(v, b, self._tau, h)
        w = drift(v, kappa, slip, h)
        wy = np.full(n, p.q_y)
        wpsi = np.full(n, p.q_psi * v * v)
        wy[-1] *= p.terminal
        wpsi[-1] *= p.terminal
        d_ref = (L + K * v * v) * kappa
        rr = (p.r_rate + p.r_jerk * (v * v / L) ** 2) / (h * h)
        _condense(Phi, B, w, x0, wy, wpsi, p.q_u, rr, u_prev, d_ref, slip * v * v * kappa, self._P, self._q)
        solver = self._solver
        lo, hi = self._bounds(u_prev)
        solver.update(Px=self._P[self._rows, self._cols], q=self._q, l=lo, u=hi)
        if self._plan is not None:
            shifted = np.concatenate([self._plan[1:], self._plan[-1:]])
            solver.warm_start(x=np.clip(shifted, -veh.max_steer, veh.max_steer))
        res = solver.solve(raise_error=False)
        status = str(res.info.status)
        self.last_solve = (status, float(res.info.run_time), int(res.info.iter))
        plan = res.x
        if status == "solved" and plan is not None and np.all(np.isfinite(plan)):
            self._plan, self._plan_t = np.clip(plan, -veh.max_steer, veh.max_steer), t
            return SteeringCommand(float(self._plan[0]), self.name)
        self._cold()
        k = int((t - self._plan_t) / h + 1e-9)
        if self._plan is not None and k < n:  # the previous plan, shifted to now
            return SteeringCommand(float(self._plan[k]), self.name, f"osqp {status}: the previous plan, {k} steps on")
        ff = min(max(float(d_ref[0]), -veh.max_steer), veh.max_steer)
        why = "no plan yet" if self._plan is None else "the last plan has run out"
        return SteeringCommand(ff, self.name, f"osqp {status}: {why}, the curvature's feedforward")


def make_mpc_gps(vehicle: VehicleParams, hdmap: HDMap, params: MpcParams | None = None,
                 localization: LocalizationParams | None = None) -> MpcGps:
    return MpcGps(vehicle, hdmap, params, localization)

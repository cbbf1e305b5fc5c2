"""``stanley-plus``: Stanley in the full form its authors published for the DARPA car (Hoffmann,
Tomlin, Montemerlo, Thrun, "Autonomous automobile trajectory tracking for off-road driving",
American Control Conference 2007), on the GPS path.

    delta = psi_e + atan(k e / (k_soft + v)) + (K_us + g_r) v^2 kappa - k_yaw (r - v kappa)

(with the rear axle's share of psi_e weighed at speed, ``damping`` below)

at the pose predicted ``delay`` ahead (the actuator's dead time and lag), where

- psi_e, e: heading error and cross-track error of the front axle (as ``stanley-gps``); with the
  rear axle on a circle, psi_e is already the kinematic steering L kappa less the rear tyres'
  slip angle, so the feedforward adds only the front tyres' slip angle: (K_us + g_r) a_y, with
  K_us the understeer gradient and g_r the rear slip gain (their sum is the front tyres' slip
  per lateral acceleration, 1 / (mu g C_f)), a_y = v^2 kappa from the map's curvature;
- k: the front axle's small cross-track errors decay as exp(-k t) (de/dt = -v sin(atan(k e /
  v)) ~ -k e), with k_soft softening the term at walking pace, where k e / v would blow up;
- k_yaw: yaw-rate damping against the IMU (Hoffmann's k_d,yaw): a yaw rate r above the path's
  v kappa steers back before the heading error has grown, which damps the oscillation the
  heading and cross-track terms alone keep up through the actuator's delay;
- delay: the pose is carried on by the measured speed and yaw rate over the steering's dead
  time plus its lag, so the command is the one the car needs when it takes effect;
- preview (beyond Hoffmann): psi_e holds the kinematic steering L kappa only once the front axle
  has turned with the path (it is the path's turn from the rear axle's station to the front
  axle's nearest point, psi_path(front) - psi_path(s), plus the rear axle's heading error), so
  at a step of curvature, between two arcs of a roundabout, the command follows the front axle
  through the step and the rate-limited steering swings late. That turn is replaced by
  atan(L kappa) averaged over ``window`` around the station the rear axle reaches ``preview``
  ahead; on one arc the two are equal (the front axle's nearest point lies atan(L kappa) round
  the arc from the rear axle on it).

The gains start from physical quantities (k = 1/s, the cross-track error's time constant 1 s;
k_soft = 1 m/s; k_yaw = the steering's delay plus one control period, 0.18 s; delay = its dead
time plus lag, 0.13 s) and were then tuned on generated roads below road seed 1000
(``tools/tune_stanley_plus.py``, docs/trackers.md): k = 0.3/s, k_yaw = 0.05 s, no prediction;
then, with those gains, preview 0.35 s (the actuator's dead time and lag, 0.13 s, plus about a
third of the 0.7 s its rate limit needs to swing 20 deg between a roundabout's arcs) and window
0.35 s, which became 0.2 s when the pose below came in; then k_rtk = 0.7/s, the cross-track gain
while the fix is RTK fixed (its position good to 1-2 cm; k = 0.3/s stays for RTK float and worse,
where every drive the tuning roads saw lost was lost), with the softening k_soft at least
k / walking_gain: at walking pace the term steers at most 0.19 rad per metre of error whatever k
is (a stiffer gain is for speed; in the real maps' tight turns at 1-2 m/s it swung the steering).

The heading error's weight at speed (``damping``): with the rear axle's heading error psi and the
front axle's cross-track error e + L psi, the kinematic lateral loop of the rear axle's offset e is

    e'' + (v k_psi / L + k) e' + (v k / L) e = 0,   omega^2 = v k / L,   zeta = (v k_psi / L + k) / (2 omega)

With Hoffmann's weight k_psi = 1 it is critically damped at v = k L and ever more overdamped above:
at 100 km/h the car's heading answers the steering in L / v = 0.1 s, so any error of the IMU's yaw
(an INS's slow wander of 0.1 deg, which no fix can tell from the car's heading inside a window) is
steered one to one. While the fix is RTK fixed, ``damping`` weighs the heading error (about its steady
state on a curve, the rear tyres' slip angle g_r (v^2 kappa - g sin(bank)), which keeps its weight)
k_psi = min(1, 2 zeta sqrt(k L / v)), which keeps the loop's damping ratio at zeta + k / (2 omega), at
least zeta, and leaves the weight 1 below v = 4 zeta^2 k L (6.8 km/h for zeta = 0.5 with k_rtk on the
Ioniq); the kinematic feedforward and the cross-track term keep their weights, so a curve is held as
before. With RTK float or worse the weight stays 1: the position then wanders by decimetres, and the
heading is the better of the two to steer on. zeta = 0.5 (``ONE_GAIN``, the hybrid's row: 1.0) is the
choice of ``tools/tune_stanley_plus.py``'s damping stage on the tuning roads (docs/trackers.md).

Its pose (beyond ``stanley-gps``'s, ``LOCALIZATION``): the IMU yaw carried on to the cycle's time
with the yaw rate (a sample 10 ms old lags 0.09 deg in a 53 m curve at 30 km/h) and without the
bias the RTK track shows (``trackers/heading.py``): a heading error b holds the car
(k_soft + v) tan(b) / k off the path, 7 cm for 0.1 deg at 40 km/h with k = 0.3/s (4 cm with k_rtk).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hybridtrack.errors import MapError, ObservationError
from hybridtrack.trackers.base import Observation, SteeringCommand, require_map
from hybridtrack.trackers.heading import HEADING, rear_slip, rtk_fixed
from hybridtrack.trackers.localization import N_WAYPOINTS, LocalizationParams, MapFollower
from hybridtrack.trackers.spline import nearest_sample
from hybridtrack.units import wrap_angle
from hybridtrack.vehicle.params import VehicleParams

if TYPE_CHECKING:
    from hybridtrack.maps.hdmap import HDMap


@dataclass(frozen=True)
class StanleyPlusParams:
    rate_hz: float = 20.0  # [Hz] the pose is carried on between fixes, so it can run at the observer's rate
    k: float = 0.3  # [1/s] cross-track gain: small errors decay with time constant 1/k
    k_rtk: float | None = 0.7  # [1/s] the cross-track gain while the fix is RTK fixed with HDOP below 3 (None: k):
    # 1-2 cm of position noise then, against 0.1-1 m with RTK float or worse, where a stiff gain steers on the noise
    k_soft: float = 1.0  # [m/s] softening of the cross-track term at low speed ...
    walking_gain: float | None = 0.19  # [rad/m] ... at least k / walking_gain: at standstill the term steers at
    # most this much per metre of error, whatever k is (None: k_soft alone)
    k_yaw: float | None = 0.05  # [s] yaw-rate damping (None: the steering's dead time + lag + one period)
    delay: float | None = 0.0  # [s] the pose is predicted this far ahead (None: dead time + lag)
    feedforward: bool = True  # the front tyres' slip angle, (K_us + g_r) v^2 kappa
    preview: float | None = 0.35  # [s] kinematic feedforward previewed this far (None: Hoffmann's heading term alone)
    window: float = 0.2  # [s] the kinematic feedforward averaged over this time, centred on the preview
    swing_preview: bool = False  # the preview shrinks to the steering's delay plus the time its rate limit needs
    # for the swing ahead (``preview`` at most): a clothoid's slow ramp is met late, a roundabout's step early
    damping: float | None = 0.5  # [-] while the fix is RTK fixed, the lateral loop's damping ratio held at least at
    # zeta at speed: the rear axle's heading error weighed k_psi = min(1, 2 zeta sqrt(k L / v)) (None: 1, Hoffmann's)
    step: float = 0.1  # [m] resampling of the map points

    def __post_init__(self):
        for name in ("preview", "window"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"StanleyPlusParams.{name} is a time of at least 0 s, not {value}")
        for name, what in (("k", "a gain of at least 0 /s"), ("k_rtk", "a gain of at least 0 /s"),
                           ("k_soft", "a speed above 0 m/s"), ("walking_gain", "a gain above 0 rad/m"),
                           ("damping", "a damping ratio above 0")):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and (value >= 0.0 if name in ("k", "k_rtk")
                                                                    else value > 0.0)):
                raise ValueError(f"StanleyPlusParams.{name} is {what}, not {value}")


STANLEY_PLUS = StanleyPlusParams()
# k at every fix quality: the hybrid's Stanley row, whose fault and road campaigns ran with it (k_rtk is not yet
# tried there: docs/trackers.md), with its own damping (tools/tune_stanley_plus.py's damping stage)
ONE_GAIN = StanleyPlusParams(k_rtk=None, walking_gain=None, damping=1.0)
LOCALIZATION = LocalizationParams(yaw_to_now=True, heading=HEADING)


class StanleyPlusGps(MapFollower):
    """``stanley-plus``: the full Stanley on the HD map's path, located with GNSS and IMU (the
    same map match and pose as ``stanley-gps``), with the map's curvature and the IMU's yaw rate.

    Examples
    --------
    >>> from hybridtrack.maps.scenario import load_scenario
    >>> from hybridtrack.vehicle import IONIQ_ELECTRIC_2020
    >>> road = load_scenario("slight_curve")
    >>> StanleyPlusGps(IONIQ_ELECTRIC_2020, road.hdmap).rate_hz
    20.0
    """

    name = "stanley-plus"
    needs = frozenset({"gnss", "imu"})
    motion = (0.0, 0.0, 0.0)  # (dx [m], dy [m], dyaw [rad]) the car moves in its own frame over the steering's
    # dead time beyond the vehicle's: steer from there (an observer that measures it sets it: observer/actuator.py)

    def __init__(self, vehicle: VehicleParams, hdmap: HDMap, params: StanleyPlusParams | None = None,
                 localization: LocalizationParams | None = None):
        self._follow(require_map(hdmap, self.name), vehicle, localization if localization is not None else LOCALIZATION)
        self.vehicle = vehicle
        self.p = p = params if params is not None else STANLEY_PLUS
        self.rate_hz = p.rate_hz
        self.hdmap = hdmap
        self._delay = p.delay if p.delay is not None else vehicle.steer_dead_time + vehicle.steer_lag
        self._k_yaw = p.k_yaw if p.k_yaw is not None else (vehicle.steer_dead_time + vehicle.steer_lag
                                                           + 1.0 / p.rate_hz)
        kin = np.arctan(vehicle.wheelbase * hdmap.route.kappa)
        if not np.isfinite(kin).all():
            raise MapError(f"{self.name} needs a finite curvature along the map's route")
        self._kin_sum = np.concatenate([[0.0], np.cumsum(kin)])
        self._slip = (vehicle.understeer_gradient + vehicle.rear_slip_gain) if p.feedforward else 0.0
        self._rear_slip = vehicle.rear_slip_gain
        self._lead = vehicle.steer_dead_time + vehicle.steer_lag  # [s] the shortest swing preview

        def gain(k: float) -> tuple[float, float]:  # (k [1/s], its softening [m/s])
            return k, p.k_soft if p.walking_gain is None else max(p.k_soft, k / p.walking_gain)

        self._gains = gain(p.k), gain(p.k_rtk if p.k_rtk is not None else p.k)  # (otherwise, RTK fixed)
        self.reset()

    def reset(self, steer: float = 0.0, station: float | None = None) -> None:
        self._steer = steer
        self.client.reset(station)

    def command(self, obs: Observation) -> SteeringCommand:
        pose, rows, lo = self.client.locate(obs)
        r = obs.imu.yaw_rate if obs.imu is not None else math.nan
        if not math.isfinite(r):
            raise ObservationError(f"{self.name} needs a finite IMU yaw rate, got {r}")
        fix = obs.gnss  # (locate has checked it: fresh, with a position)
        rtk = fix is not None and rtk_fixed(fix)
        return SteeringCommand(self.steer_window(rows, lo, lo + N_WAYPOINTS, pose.x, pose.y, pose.yaw, pose.v, r,
                                                 self.client.s, rtk), self.name)

    def steer_window(self, rows, lo: int, hi: int, x: float, y: float, yaw: float, v: float, yaw_rate: float,
                     station: float, rtk: bool = False) -> float:
        """One cycle on the evenly spaced map rows[lo:hi] from the rear axle's waypoint on, the pose
        (x, y, yaw) of the rear axle matched at ``station``, speed v and IMU yaw rate; ``rtk``: the
        fix is RTK fixed with a good HDOP (the cross-track gain ``k_rtk``, otherwise ``k``)."""
        veh, p = self.vehicle, self.p
        dx, dy, dyaw = self.motion
        if dx != 0.0 or dy != 0.0 or dyaw != 0.0:
            c, s = math.cos(yaw), math.sin(yaw)
            x, y, yaw = x + c * dx - s * dy, y + s * dx + c * dy, yaw + dyaw
            station += dx  # (the map points are 1 m apart: where the search for the front axle starts)
        tau = self._delay
        ahead = v * tau  # where the car is when this command takes effect
        yaw_p = yaw + yaw_rate * tau
        mid = yaw + 0.5 * yaw_rate * tau
        xp, yp = x + ahead * math.cos(mid), y + ahead * math.sin(mid)
        L = veh.wheelbase
        fx, fy = xp + L * math.cos(yaw_p), yp + L * math.sin(yaw_p)
        near = min(round(L + ahead + dx), hi - lo - 1)
        px, py, path_yaw = nearest_sample(rows, fx, fy, p.step, near, lo, hi - lo)
        e = (fx - px) * math.sin(path_yaw) - (fy - py) * math.cos(path_yaw)  # > 0: front axle right of the path
        hd = self.hdmap
        kappa = float(hd.route.kappa[hd.index(station + L + ahead)])
        # with the rear axle on a circle and tangent to it, the front axle lies L^2 kappa / 2 outside it:
        # that offset is the geometry of following the path, not an error to steer against
        e -= 0.5 * L * L * kappa
        k, k_soft = self._gains[rtk]
        delta = (wrap_angle(path_yaw - yaw_p) + math.atan(k * e / (k_soft + max(v, 0.0)))
                 + self._slip * v * v * kappa - self._k_yaw * (yaw_rate - v * kappa))
        if p.preview is not None:
            # psi_e is the path's turn from the rear axle's station to the front axle's nearest point (atan(L kappa)
            # only once the front axle has turned with the path) plus the rear axle's heading error; that turn is
            # replaced by the kinematic angle atan(L kappa) for the rear axle on the path, averaged over the window
            # around the station it reaches in ``preview``: the swing between two arcs starts early
            s_r, speed = station + ahead, v if v > 0.0 else 0.0
            i_r = hd.index(s_r)
            yaw_r = float(hd.route.yaw[i_r])  # the path's at the rear axle's station
            implicit = wrap_angle(path_yaw - yaw_r)
            half = 0.5 * speed * p.window
            kin = self._kin_mean(s_r + speed * p.preview, half)
            if p.swing_preview:  # the swing to the steering previewed, at the rate limit, after the actuator's delay
                swing = abs(kin - self._kin_mean(s_r, 0.0))
                preview = min(p.preview, self._lead + swing / veh.max_steer_rate)
                if preview < p.preview:
                    kin = self._kin_mean(s_r + speed * preview, half)
            delta += kin - implicit
            if rtk and p.damping is not None and speed > 0.0:  # the rear axle's heading error, weighed for damping
                k_psi = 2.0 * p.damping * math.sqrt(k * L / speed)
                if k_psi < 1.0:  # (about its steady state on the curve: the heading the rear tyres' slip turns in)
                    steady = -rear_slip(self._rear_slip, speed, speed * float(hd.route.kappa[i_r]), float(hd.bank[i_r]))
                    delta += (k_psi - 1.0) * (wrap_angle(yaw_r - yaw_p) - steady)
        lim = veh.max_steer
        self._steer = lim if delta > lim else -lim if delta < -lim else delta
        return self._steer


    def _kin_mean(self, centre: float, half: float) -> float:
        """The kinematic steering atan(L kappa) averaged over the map stations centre +- half [m]."""
        i0, i1 = self.hdmap.index(centre - half), self.hdmap.index(centre + half)
        return float(self._kin_sum[i1 + 1] - self._kin_sum[i0]) / (i1 + 1 - i0)


def make_stanley_plus(vehicle: VehicleParams, hdmap: HDMap, params: StanleyPlusParams | None = None,
                      localization: LocalizationParams | None = None) -> StanleyPlusGps:
    return StanleyPlusGps(vehicle, hdmap, params, localization)

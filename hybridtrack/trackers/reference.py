"""The reference "human" driver: a documented smooth expert that drives the ideal path with true state.

It is the source of the reference steering for RMSE(steer) (SPEC section 9) and drives the
shadow-mode runs. It knows its car (wheelbase and understeer gradient) and reads the true
rear-axle state and the HD map, like a skilled driver who sees the road perfectly:

    kappa_p  = curvature of the ideal path at the preview station s + v * t_preview
    delta_ff = atan(L * kappa_p) + K_us * (v^2 * kappa_p - g sin(bank))   (steady-state cornering)
    delta_fb = -(L / D^2) * e_y - (2 zeta L / D) * sin(e_chi)       (lateral error dynamics)
    D        = max(D_min, v * T_D)                                  (a distance, not a gain)
    delta    = first-order lag (tau_h) of delta_ff + delta_fb, clipped to the angle limit

e_chi is the course error of the rear axle (velocity direction minus path yaw): e_y' = v sin(e_chi)
holds for it exactly, with or without body slip. With D = v / omega the closed loop of the
lateral error is a second-order system of natural frequency omega = 1 / T_D and damping zeta,
whatever the speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from hybridtrack.errors import ObservationError
from hybridtrack.trackers.base import Observation, SteeringCommand, require_map
from hybridtrack.units import G, wrap_angle
from hybridtrack.vehicle.params import VehicleParams

if TYPE_CHECKING:
    from hybridtrack.maps.hdmap import HDMap


@dataclass(frozen=True)
class ReferenceDriverParams:
    rate_hz: float = 50.0  # [Hz]
    t_preview: float = 0.40  # [s] curvature preview: actuator dead time + lag + own lag + yaw build-up
    t_distance: float = 0.9  # [s] T_D: the error closes with omega = 1 / T_D
    d_min: float = 8.0  # [m] D at walking pace
    zeta: float = 0.9  # [-] damping of the lateral error
    tau: float = 0.10  # [s] tau_h, the driver's own smoothing


class ReferenceDriver:
    """The ``reference`` driver: reads the true state (``obs.truth``) and the map.

    Examples
    --------
    >>> from hybridtrack.maps import load_scenario
    >>> from hybridtrack.trackers import Observation
    >>> from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as car
    >>> ReferenceDriver(car, load_scenario("straight").hdmap).command(Observation(t=0.0, speed=5.0))
    Traceback (most recent call last):
    ...
    hybridtrack.errors.ObservationError: the reference driver needs the true state (obs.truth)
    """

    name = "reference"
    needs = frozenset({"truth"})

    def __init__(self, vehicle: VehicleParams, hdmap: HDMap, params: ReferenceDriverParams | None = None):
        self.vehicle = vehicle
        self.hdmap = require_map(hdmap, self.name)
        self.bank = hdmap.bank
        self.p = params or ReferenceDriverParams()
        self.rate_hz = self.p.rate_hz
        self.reset()

    def reset(self, steer: float = 0.0) -> None:
        self._steer = steer
        self._s: float | None = None

    def command(self, obs: Observation) -> SteeringCommand:
        st = obs.truth
        if st is None:
            raise ObservationError("the reference driver needs the true state (obs.truth)")
        proj = self.hdmap.project(st.x, st.y, self._s)
        self._s = proj.s
        p, veh = self.p, self.vehicle
        v = max(st.v, 0.0)
        route = self.hdmap.route
        ip = self.hdmap.index(proj.s + v * p.t_preview)
        kappa = float(route.kappa[ip])
        # the tyres carry the lateral acceleration that the road's bank does not
        a_tyres = v * v * kappa - G * math.sin(float(self.bank[ip]))
        delta_ff = math.atan(veh.wheelbase * kappa) + veh.understeer_gradient * a_tyres
        d = max(p.d_min, v * p.t_distance)
        # course of the rear axle (its velocity direction), not the yaw: with body slip in a curve
        # the nose points inside the path, and yaw error would leave a steady lateral offset
        v_lat_rear = v * math.sin(st.slip) - veh.cg_to_rear * st.yaw_rate
        course = st.yaw + math.atan2(v_lat_rear, max(v * math.cos(st.slip), 0.1))
        e_psi = wrap_angle(course - proj.yaw)
        delta_fb = -(veh.wheelbase / d**2) * proj.lateral - (2 * p.zeta * veh.wheelbase / d) * math.sin(e_psi)
        target = delta_ff + delta_fb
        alpha = 1.0 - math.exp(-1.0 / (p.rate_hz * p.tau))
        self._steer += alpha * (target - self._steer)
        self._steer = min(max(self._steer, -veh.max_steer), veh.max_steer)
        return SteeringCommand(self._steer, source=self.name)


def make_reference(vehicle: VehicleParams, hdmap: HDMap, params: ReferenceDriverParams | None = None
                   ) -> ReferenceDriver:
    return ReferenceDriver(vehicle, hdmap, params)

"""``pp-plus``: Pure pursuit with a look-ahead adapted to speed, to the path's turn ahead and, on
the vision path, to how far the lanes are seen; on the GPS path (``pp-plus``) or the vision path
(``pp-plus-vision``), otherwise ``pp-gps`` and ``pp-vision`` (the paper's filter and rate
compensation, ``pure_pursuit.py``).

    ld = max(ld_min, min(ld(v),  d_turn,  reach - margin,  ld_max))

- ld(v): the paper's look-ahead (eq. 2, 16-24 m), or ld0 + t_la v with a preview time t_la;
- d_turn: the distance to the first path point whose direction has turned more than ``arc_max``
  from the path's direction at the car: a look-ahead tracker starts to turn when its target
  enters a curve, ld before the car does, and cuts in by about ld^2 kappa / 2 where the
  curvature changes (clothoids, S-bends, a curve's entry); bounding the turn within ld bounds that;
- reach - margin (vision only): the vision path ends at the farthest point of the ego lane's lines
  seen (``LaneFit.span``), and in a tight curve the lane leaves the top view sideways long before
  the paper's ld: without the bound the target would sit on the path's last point, or the fits'
  extrapolation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from hybridtrack.errors import ObservationError
from hybridtrack.jit import jit
from hybridtrack.trackers.base import Observation
from hybridtrack.trackers.geometry import lookahead_distance
from hybridtrack.trackers.localization import LocalizationParams
from hybridtrack.trackers.pure_pursuit import PP_VISION, PurePursuitGps, PurePursuitParams, PurePursuitVision
from hybridtrack.vehicle.params import VehicleParams

if TYPE_CHECKING:
    from hybridtrack.maps.hdmap import HDMap


@dataclass(frozen=True)
class LookaheadParams:
    t_la: float | None = None  # [s] preview time of ld0 + t_la v (None: the paper's ld(v), eq. 2)
    ld0: float = 4.0  # [m] with t_la: the look-ahead at a standstill
    ld_min: float = 5.0  # [m]
    ld_max: float = 25.0  # [m]
    arc_max: float = 0.35  # [rad] the path may turn at most this much within the look-ahead
    reach_margin: float = 1.0  # [m] (vision) the target stays this far inside the lanes' visible reach
    ld_rate: float | None = None  # [m/s] the look-ahead moves at most this fast (None: at once)


# the defaults of pp-plus-vision and pp-plus (tools/tune_pp_plus.py on the tuning roads, docs/trackers.md)
LOOKAHEAD_VISION = LookaheadParams(t_la=1.6, arc_max=0.35, ld_min=8.0, ld_rate=5.0)
LOOKAHEAD_GPS = LookaheadParams(t_la=1.6, arc_max=0.6)


class Lookahead:
    """The rule above with its state: the look-ahead moves towards the rule's value at most
    ``ld_rate`` per second (the bounds jump with each frame's fits and each path point)."""

    def __init__(self, params: LookaheadParams):
        self.p = params
        self.reset()

    def reset(self) -> None:
        self.ld: float | None = None  # [m] the look-ahead of the last cycle

    def __call__(self, v: float, d_turn: float, reach: float, dt: float) -> float:
        target = lookahead(v, d_turn, reach, self.p)
        if not math.isfinite(target):
            raise ObservationError(f"no finite look-ahead for speed {v}, turn distance {d_turn}, reach {reach}")
        rate, ld = self.p.ld_rate, self.ld
        if ld is None or rate is None:
            self.ld = target
        else:
            step = rate * dt
            self.ld = ld + (step if target - ld > step else -step if target - ld < -step else target - ld)
        return self.ld

    def along(self, rows, lo: int, hi: int, ox: float, oy: float, v: float, reach: float, dt: float) -> float:
        """This cycle's look-ahead on the path rows[lo:hi] read from (ox, oy) (``reach``: see above)."""
        return self(v, _turn_distance(rows, lo, hi, ox, oy, self.p.arc_max, self.p.ld_max), reach, dt)


@jit
def _turn_distance(rows, lo, hi, ox, oy, arc_max, cap):
    """The distance from (ox, oy) to the first point of rows[lo:hi] where the path's direction
    has turned more than ``arc_max`` from its first segment's; ``cap`` if it never does."""
    h0 = math.atan2(rows[lo + 1, 1] - rows[lo, 1], rows[lo + 1, 0] - rows[lo, 0])
    for k in range(lo + 1, hi - 1):
        h = math.atan2(rows[k + 1, 1] - rows[k, 1], rows[k + 1, 0] - rows[k, 0])
        d = (h - h0 + math.pi) % (2.0 * math.pi) - math.pi
        if abs(d) > arc_max:
            dist = math.hypot(rows[k, 0] - ox, rows[k, 1] - oy)
            return dist if dist < cap else cap
    return cap


def lookahead(v: float, d_turn: float, reach: float, p: LookaheadParams) -> float:
    """ld of the rule above [m] (``reach``: inf where the path is not seen but known)."""
    v = max(v, 0.0)
    ld = min(lookahead_distance(v) if p.t_la is None else p.ld0 + p.t_la * v, d_turn, reach - p.reach_margin, p.ld_max)
    return max(ld, p.ld_min)


class _Adapted:
    """What both pp-plus trackers add to their paper tracker: the look-ahead rule and its state.
    Mixed in before it."""

    look: Lookahead

    @property
    def ld(self) -> float | None:
        """[m] the look-ahead of the last command."""
        return self.look.ld

    def reset(self, steer: float = 0.0, *args, **kwargs) -> None:  # (the GPS tracker's also takes a station)
        super().reset(steer, *args, **kwargs)
        self.look.reset()


class PurePursuitPlusVision(_Adapted, PurePursuitVision):
    """``pp-plus-vision``: ``pp-vision`` (its filter, checks and path) with the adapted look-ahead."""

    name = "pp-plus-vision"

    def __init__(self, vehicle: VehicleParams, params: PurePursuitParams | None = None,
                 look: LookaheadParams | None = None):
        self.look = Lookahead(look if look is not None else LOOKAHEAD_VISION)
        super().__init__(vehicle, params if params is not None else PP_VISION)

    def _lookahead(self, obs: Observation, rows, lo: int, hi: int, ox: float, oy: float) -> float:
        # the vision path ends at the farthest point of the ego lane's lines seen (LanePipeline.path)
        return self.look.along(rows, lo, hi, ox, oy, obs.speed, float(rows[hi - 1, 0]) - ox, 1.0 / self.rate_hz)


class PurePursuitPlusGps(_Adapted, PurePursuitGps):
    """``pp-plus``: ``pp-gps`` (its filter, on the HD map's 30 waypoints) with the adapted
    look-ahead; the map is known beyond any view, so no reach bound."""

    name = "pp-plus"

    def __init__(self, vehicle: VehicleParams, hdmap: HDMap, params: PurePursuitParams | None = None,
                 localization: LocalizationParams | None = None, look: LookaheadParams | None = None):
        self.look = Lookahead(look if look is not None else LOOKAHEAD_GPS)
        super().__init__(vehicle, hdmap, params, localization)

    def _lookahead(self, pose, rows, lo: int, hi: int, ox: float, oy: float) -> float:
        return self.look.along(rows, lo, hi, ox, oy, pose.v, math.inf, 1.0 / self.rate_hz)


def make_pp_plus_vision(vehicle: VehicleParams, hdmap: HDMap | None = None, params: PurePursuitParams | None = None,
                        look: LookaheadParams | None = None) -> PurePursuitPlusVision:
    """The ``pp-plus-vision`` factory (it needs no map)."""
    return PurePursuitPlusVision(vehicle, params, look)


def make_pp_plus(vehicle: VehicleParams, hdmap: HDMap, params: PurePursuitParams | None = None,
                 localization: LocalizationParams | None = None, look: LookaheadParams | None = None
                 ) -> PurePursuitPlusGps:
    return PurePursuitPlusGps(vehicle, hdmap, params, localization, look)

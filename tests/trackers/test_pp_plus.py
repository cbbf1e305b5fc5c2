"""pp-plus and pp-plus-vision: the look-ahead rule's three bounds, each doing what it is for, and
bad input refused as pp-vision refuses it."""

import math

import numpy as np
import pytest

from hybridtrack.errors import ObservationError, PathError
from hybridtrack.lanes.pipeline import LaneFit, LaneResult
from hybridtrack.sim import simulate
from hybridtrack.trackers import Observation, make_tracker
from hybridtrack.trackers.geometry import lookahead_distance
from hybridtrack.trackers.pp_plus import (
    Lookahead,
    LookaheadParams,
    PurePursuitPlusVision,
    _turn_distance,
    lookahead,
)
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR
from tests.trackers import roads


def _bend(turn_at: float, angle: float) -> np.ndarray:
    """31 points 1 m apart along x, then turning by ``angle`` in one step at ``turn_at`` m."""
    pts, x, y, h = [], 0.0, 0.0, 0.0
    for k in range(31):
        pts.append((x, y))
        if k == round(turn_at):
            h = angle
        x, y = x + math.cos(h), y + math.sin(h)
    return np.array(pts)


@pytest.mark.parametrize("fn", ["jit", "py"])
def test_the_turn_distance_is_where_the_path_has_turned_more_than_arc_max(fn):
    f = _turn_distance if fn == "jit" else _turn_distance.py
    assert f(_bend(40, 0.0), 0, 31, 0.0, 0.0, 0.35, 25.0) == 25.0  # straight: the cap
    assert f(_bend(12, 0.5), 0, 31, 0.0, 0.0, 0.35, 25.0) == pytest.approx(12.0, abs=1e-9)
    assert f(_bend(12, -0.5), 0, 31, 0.0, 0.0, 0.35, 25.0) == pytest.approx(12.0, abs=1e-9)  # either side
    assert f(_bend(12, 0.3), 0, 31, 0.0, 0.0, 0.35, 25.0) == 25.0  # a smaller turn is no bound


def test_the_lookahead_grows_with_speed_and_keeps_within_each_bound():
    paper = LookaheadParams()  # t_la None: the paper's ld(v) where no bound binds
    for v in (0.0, 5.0, 20.0):
        assert lookahead(v, 99.0, math.inf, paper) == pytest.approx(min(lookahead_distance(v), paper.ld_max))
    p = LookaheadParams(t_la=1.2)
    assert lookahead(0.0, 99.0, math.inf, p) == max(p.ld0, p.ld_min)
    assert lookahead(5.0, 99.0, math.inf, p) < lookahead(10.0, 99.0, math.inf, p)
    assert lookahead(50.0, 99.0, math.inf, p) == p.ld_max
    assert lookahead(10.0, 8.0, math.inf, p) == 8.0  # the turn ahead
    assert lookahead(10.0, 99.0, 9.0, p) == 9.0 - p.reach_margin  # the lanes' reach
    assert lookahead(10.0, 1.0, 2.0, p) == p.ld_min  # never shorter than ld_min


def test_the_lookahead_moves_at_most_ld_rate():
    look = Lookahead(LookaheadParams(t_la=1.0, ld_rate=10.0))
    assert look(10.0, 99.0, math.inf, 0.05) == pytest.approx(14.0)  # the first cycle: at once
    assert look(10.0, 9.0, math.inf, 0.05) == pytest.approx(13.5)  # then 10 m/s x 0.05 s a cycle
    assert look(10.0, 9.0, math.inf, 0.05) == pytest.approx(13.0)
    look.reset()
    assert look(10.0, 9.0, math.inf, 0.05) == pytest.approx(9.0)
    with pytest.raises(ObservationError):
        look(math.nan, 9.0, math.inf, 0.05)


def _lanes(path, reach, stamp=0.0):
    fit = LaneFit(label=2, present=True, degree=1, coefficients=(1.75, 0.0, 0.0, 0.0), span=(3.0, reach))
    return LaneResult(path=path, lane_reliability=1, offset_at_vehicle=0.0, lanes=(fit,), lane_width=3.5,
                      source="left", stamp=stamp)


def test_on_the_vision_path_the_target_stays_where_the_lanes_were_seen():
    trk = PurePursuitPlusVision(CAR, look=LookaheadParams(t_la=1.6))
    far = np.column_stack([np.linspace(3.0, 30.0, 31), np.full(31, 0.5)])  # the path ends where the lines do
    trk.command(Observation(t=0.0, speed=10.0, lanes=_lanes(far, 30.0)))
    assert trk.ld == pytest.approx(4.0 + 1.6 * 10.0)
    trk.reset()
    near = np.column_stack([np.linspace(3.0, 9.0, 31), np.full(31, 0.5)])
    trk.command(Observation(t=0.0, speed=10.0, lanes=_lanes(near, 9.0)))
    assert trk.ld == pytest.approx(8.0)
    paper = make_tracker("pp-vision", CAR, None)
    plus = make_tracker("pp-plus-vision", CAR, None)
    for trk in (paper, plus):  # bad input: as pp-vision
        with pytest.raises(ObservationError, match="no lane measurement"):
            trk.command(Observation(t=0.0, speed=5.0))
        with pytest.raises(PathError):
            trk.command(Observation(t=0.0, speed=5.0, lanes=_lanes(np.full((31, 2), np.nan), 30.0)))


def test_pp_plus_on_the_map_shortens_its_lookahead_before_a_tight_curve_and_holds_it():
    sc = roads.bend("hook", 20, 90, before=100, kmh=20)
    trk = make_tracker("pp-plus", CAR, sc.hdmap, look=LookaheadParams(t_la=1.2, arc_max=0.35))
    seen = []
    inner = trk._lookahead

    def spy(pose, rows, lo, hi, ox, oy):
        ld = inner(pose, rows, lo, hi, ox, oy)
        seen.append((trk.station, ld))
        return ld

    trk._lookahead = spy
    r = simulate(sc, trk, 0)
    assert r.success and not simulate(sc, "pp-gps", 0).success  # the paper's look-ahead cuts the 20 m curve
    far = [ld for s, ld in seen if s is not None and 20.0 < s < 60.0]  # the curve is out of reach
    near = [ld for s, ld in seen if s is not None and 99.0 < s < 101.0]  # at the curve's entry
    assert max(near) < min(far) - 2.0


def test_hybrid_takes_them_into_its_pure_pursuit_rows_when_asked():
    from dataclasses import replace

    from hybridtrack.errors import HybridtrackError
    from hybridtrack.observer.hybrid import IMPROVED, Hybrid
    from hybridtrack.trackers.pp_plus import PurePursuitPlusGps

    sc = roads.road("line", [{"type": "straight", "length": 120}])
    assert IMPROVED.pure_pursuit == "pp"
    paper = Hybrid(CAR, sc.hdmap, IMPROVED)
    plus = Hybrid(CAR, sc.hdmap, replace(IMPROVED, pure_pursuit="pp-plus"))
    assert type(paper.trackers["pp-vision"]).__name__ == "PurePursuitVision"
    assert isinstance(plus.trackers["pp-vision"], PurePursuitPlusVision)
    assert isinstance(plus.trackers["pp-gps"], PurePursuitPlusGps)
    assert plus.preview is not paper.preview  # its foresight rolls out the new look-ahead
    assert simulate(sc, plus, 0).success
    with pytest.raises(HybridtrackError, match="pp or pp-plus"):
        Hybrid(CAR, sc.hdmap, replace(IMPROVED, pure_pursuit="pp-fancy"))

import numpy as np
import pytest

from hybridtrack.errors import PathError
from hybridtrack.maps.hdmap import LaneLayout
from hybridtrack.maps.scenario import load_scenario


def test_global_path_is_30_points_one_metre_apart_ahead():
    hd = load_scenario("steep_curve").hdmap
    path = hd.global_path(50.0)
    assert path.shape == (30, 2)
    steps = np.hypot(*np.diff(path, axis=0).T)
    assert np.allclose(steps, 1.0, atol=0.01)
    proj = hd.project(*path[0])
    assert proj.s == pytest.approx(50.0, abs=0.01) and abs(proj.lateral) < 1e-4


def test_global_path_at_the_very_end_is_an_error():
    hd = load_scenario("straight").hdmap
    with pytest.raises(PathError, match="route's end"):
        hd.global_path(hd.length - 10.0)


def test_projection_gives_signed_lateral_offset():
    hd = load_scenario("slight_curve").hdmap
    i = hd.index(120.0)
    r = hd.route
    for lat in (-1.2, 0.0, 0.7):
        x = r.x[i] - lat * np.sin(r.yaw[i])
        y = r.y[i] + lat * np.cos(r.yaw[i])
        for hint in (None, 118.0):
            p = hd.project(x, y, hint)
            assert p.lateral == pytest.approx(lat, abs=1e-4)
            assert p.s == pytest.approx(120.0, abs=0.01)
    s, lat, _ = hd.project_many(np.array([[r.x[i], r.y[i]]]), np.array([120.0]))
    assert s[0] == pytest.approx(120.0) and lat[0] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("name", ["roundabout", "shuttle"])
def test_projection_is_the_nearest_route_sample_and_the_compiled_loop_is_the_python_one(name):
    from hybridtrack.maps.hdmap import _project

    hd = load_scenario(name).hdmap
    r, rng = hd.route, np.random.default_rng(0)
    table = np.column_stack([r.x, r.y, np.cos(r.yaw), np.sin(r.yaw), r.s, r.yaw])  # the kernel's input, by its doc
    for k in range(300):
        i = int(rng.integers(0, len(r.s)))
        off = rng.normal(0.0, 2.0)
        x, y = r.x[i] - off * np.sin(r.yaw[i]), r.y[i] + off * np.cos(r.yaw[i])
        hint = None if k % 2 else max(float(r.s[i] + rng.normal(0.0, 2.0)), 0.0)
        p = hd.project(x, y, hint)
        d2 = (r.x - x) ** 2 + (r.y - y) ** 2
        if hint is not None:  # the nearest near the hint (the shuttle's route passes itself elsewhere)
            d2[np.abs(r.s - hint) > 8.0] = np.inf
        assert d2[p.index] <= d2.min() + 1e-6
        assert p.yaw == r.yaw[p.index]
        assert tuple(p) == _project.py(table, x, y, -1.0 if hint is None else hint, 8.0, 0.1)


@pytest.mark.parametrize(
    ("name", "station", "expected"),
    [("roundabout", 60.0, True), ("roundabout", 25.0, True), ("roundabout", 5.0, False),
     ("intersection", 60.0, True), ("steep_curve", 80.0, False), ("slight_curve", 100.0, False),
     ("junctions", 60.0, False), ("straight", 50.0, False)],
)
def test_road_information_flags_complex_roads(name, station, expected):
    hd = load_scenario(name).hdmap
    info = hd.road_info(station)
    assert info.complex is expected
    if name == "steep_curve":
        assert info.min_radius_ahead == pytest.approx(53.0, rel=1e-3)  # steep, but not complex


def test_lane_layout_corridor_and_boundaries():
    two_way = LaneLayout(width=3.5, same_direction=1, opposing=1, ego=1)
    assert two_way.corridor == (1.75, 1.75)
    assert [(o, k) for o, k, _ in two_way.boundaries()] == [(-1.75, "curb"), (1.75, "center"), (5.25, "curb")]
    four = LaneLayout(width=3.25, same_direction=2, opposing=2, ego=2)
    assert four.corridor == pytest.approx((1.625, 4.875))  # centre line on the left, curb two lanes right
    oneway = LaneLayout(width=3.5, same_direction=3, opposing=0, ego=2)
    kinds = [k for _, k, _ in oneway.boundaries()]
    assert kinds == ["curb", "lane", "lane", "curb"]


def test_markings_follow_the_zones():
    hd = load_scenario("junctions").hdmap
    right = next(b for b in hd.boundaries if abs(b.offset + 1.75) < 1e-9)
    mouth = ((right.s >= 55) & (right.s < 80)) | ((right.s >= 215) & (right.s < 240))
    assert np.all(right.marking[mouth] == 0) and np.all(right.marking[~mouth] == 1)
    centre = next(b for b in hd.boundaries if b.kind == "center")
    assert np.all(centre.marking[(centre.s >= 135) & (centre.s < 160)] == 0)


def test_corridor_excess_equals_the_corners_projected_one_by_one():
    import math

    from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

    fp = np.array(IONIQ_ELECTRIC_2020.footprint())
    rng = np.random.default_rng(4)
    for name in ("roundabout", "intersection"):
        hd = load_scenario(name).hdmap
        r = hd.route
        for _ in range(500):
            i = int(rng.integers(0, len(r.s)))
            lat, yaw = rng.uniform(-4, 4), float(r.yaw[i]) + rng.uniform(-0.6, 0.6)
            x, y = r.x[i] - lat * math.sin(r.yaw[i]), r.y[i] + lat * math.cos(r.yaw[i])
            c, sn = math.cos(yaw), math.sin(yaw)
            corners = np.column_stack([x + c * fp[:, 0] - sn * fp[:, 1], y + sn * fp[:, 0] + c * fp[:, 1]])
            _, clat, ci = hd.project_many(corners, np.full(4, r.s[i]))
            expected = ((clat - hd.corridor_left[ci]).max(), (-clat - hd.corridor_right[ci]).max())
            assert hd.corridor_excess(x, y, yaw, fp, r.s[i]) == expected

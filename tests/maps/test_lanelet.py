"""Lanelet2 maps: the export/import round trip on the nine built-ins, the real maps of
../shared/data/maps, and bad input."""

from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("lanelet2", reason="Lanelet2 maps need the maps extra (pip install 'hybridtrack[maps]')")

from hybridtrack.errors import MapError, ScenarioError  # noqa: E402
from hybridtrack.maps.lanelet import SHOULDER, export_osm, load_lanelet_map, route_hdmap  # noqa: E402
from hybridtrack.maps.scenario import builtin_names, lanelet_scenario, load_scenario  # noqa: E402
from hybridtrack.sim import simulate  # noqa: E402

MAPS = Path(__file__).resolve().parents[3] / "shared" / "data" / "maps"
KARLSRUHE = (49.0, 8.4)  # the origin its README names
# (file, from, to, origin, route length [m] as the README lists it)
ROUTES = [
    ("lanelet2_mapping_example.osm", 45252, 45566, KARLSRUHE, 497.5),
    ("lanelet2_mapping_example.osm", 4819270741178254817, 9037740909199276460, KARLSRUHE, 309.7),
    ("autoware_test_utils_common.osm", 17, 10333, None, 149.4),
    ("autoware_test_utils_intersection.osm", 3010622, 3008992, None, 1072.9),
    ("autoware_test_utils_consecutive_turn.osm", 498, 493, None, 502.8),
    ("autoware_test_utils_2km_test.osm", 4458, 9837, None, 2000.0),
    ("autoware_validator_roundabout.osm", 18322, 18479, None, 96.0),
]
needs_maps = pytest.mark.skipif(not MAPS.is_dir(), reason=f"the shared map data is not at {MAPS}")


def _marking_by_sample(hd, side):
    """Per route sample, the marking code of the ego lane's line on ``side`` (-1 where none)."""
    n = len(hd.route.s)
    out = np.full(n, -1)
    for b in hd.boundaries:
        if b.side == side:
            out[np.clip(np.rint(b.s / 0.1).astype(int), 0, n - 1)] = b.marking
    return out


@pytest.mark.parametrize("name", builtin_names())
def test_a_scenario_exported_as_lanelet2_loads_back_to_the_same_hd_map(name, tmp_path):
    from scipy.spatial import cKDTree

    sc = load_scenario(name)
    first, last = export_osm(sc, tmp_path / f"{name}.osm")
    back = lanelet_scenario(tmp_path / f"{name}.osm", first, last)
    a, b = sc.hdmap, back.hdmap
    assert b.utm_zone == a.utm_zone and b.length == pytest.approx(a.length, abs=0.01)
    n = min(len(a.route.s), len(b.route.s))
    assert np.max(cKDTree(b.route.xy).query(a.route.xy)[0]) < 0.01  # the centre line within 1 cm
    assert np.max(np.hypot(a.route.x[:n] - b.route.x[:n], a.route.y[:n] - b.route.y[:n])) < 0.01  # at each station
    for tag in a.tags:
        assert np.array_equal(a.tags[tag][:n], b.tags[tag][:n]), tag
    for side in (-1, 1):
        same = _marking_by_sample(a, side)[:n] == _marking_by_sample(b, side)[:n]
        assert same.mean() > 0.997, (side, np.flatnonzero(~same)[:5] * 0.1)  # a few samples where layouts change
    assert np.allclose(a.speed_limit[:n], b.speed_limit[:n], rtol=1e-12)
    assert np.allclose(a.corridor_left[:n], b.corridor_left[:n]) and np.allclose(a.corridor_right[:n],
                                                                                   b.corridor_right[:n])
    assert np.allclose(a.bank[:n], b.bank[:n], atol=1e-12)


def test_the_export_command_writes_a_scenario_file_that_drives_its_route(tmp_path):
    from typer.testing import CliRunner

    from hybridtrack.cli.main import app

    out = CliRunner().invoke(app, ["maps", "export", "tunnel", "--osm", str(tmp_path / "tunnel.osm")])
    assert out.exit_code == 0, out.output
    sc = load_scenario(tmp_path / "tunnel.yaml")
    original = load_scenario("tunnel")
    assert sc.gnss_zones == original.gnss_zones and sc.start == original.start
    assert sc.hdmap.length == pytest.approx(original.hdmap.length, abs=0.01)


@needs_maps
@pytest.mark.parametrize(("file", "start", "goal", "origin", "length"), ROUTES,
                         ids=[f"{r[0][:-4]}-{r[1]}" for r in ROUTES])
def test_every_listed_route_of_the_real_maps_is_driven_to_its_end_by_the_reference(file, start, goal, origin,
                                                                                      length):
    sc = lanelet_scenario(MAPS / file, start, goal, origin)
    hd = sc.hdmap
    assert hd.length == pytest.approx(length, rel=0.01)  # the README's sum of lanelet centre lines
    assert np.all(np.isfinite(hd.corridor_left)) and np.all(hd.speed_limit > 0.0)
    assert any(b.side == 1 for b in hd.boundaries) and any(b.side == -1 for b in hd.boundaries)
    r = simulate(sc, "reference", seed=0)
    assert r.success, r.failure_reason
    assert r.s[-1] >= r.finish_m - 0.5


@needs_maps
def test_the_maps_say_where_the_road_is_complex():
    def tagged(file, start, goal, origin=None):
        hd = lanelet_scenario(MAPS / file, start, goal, origin).hdmap
        return {t for t, v in hd.tags.items() if v.any()}

    assert "roundabout" in tagged("autoware_validator_roundabout.osm", 18322, 18479)  # its (dropped) element
    assert "intersection" in tagged("autoware_test_utils_common.osm", 17, 10333)  # turn_direction, lights
    assert "roundabout" in tagged("lanelet2_mapping_example.osm", 45252, 45566, KARLSRUHE)  # a ring, no element
    assert tagged("autoware_test_utils_2km_test.osm", 4458, 9837) == set()


@needs_maps
def test_autoware_local_coordinates_are_kept_and_dropped_elements_reported():
    m = load_lanelet_map(MAPS / "autoware_validator_roundabout.osm")
    assert m.frame == "local_x/local_y" and m.utm_zone == 35 and m.dropped == {"roundabout": 1}
    assert any("roundabout x1" in note for note in m.notes)
    straight = load_lanelet_map(MAPS / "autoware_test_utils_2km_test.osm")  # no lat/lon at all: placed, and said so
    assert any("no node has lat/lon" in note for note in straight.notes)
    hd, _ = route_hdmap(straight, straight.route(4458, 9837))
    assert np.ptp(hd.route.yaw) < 1e-6 and hd.lane_width.mean() == pytest.approx(3.5, abs=0.01)
    # both lanes run our way; beyond the left one only its painted edge line: a shoulder
    assert hd.corridor_left.mean() == pytest.approx(3.5 + 1.75 + SHOULDER, abs=0.02)


@needs_maps
def test_bad_routes_and_maps_are_typed_errors(tmp_path):
    m = load_lanelet_map(MAPS / "autoware_validator_roundabout.osm")
    with pytest.raises(MapError, match="lanelet 123 does not exist"):
        m.route(123, 18479)
    with pytest.raises(MapError, match="no route from lanelet 18479 to lanelet 18322"):
        m.route(18479, 18322)  # against the direction of travel
    with pytest.raises(MapError, match="no such file"):
        load_lanelet_map(tmp_path / "missing.osm")
    (tmp_path / "broken.osm").write_text("<osm><node id='1' lat='49' lon='8'")
    with pytest.raises(MapError, match="not a readable OSM XML"):
        load_lanelet_map(tmp_path / "broken.osm")
    (tmp_path / "empty.osm").write_text("<osm version='0.6'><node id='1' lat='49.0' lon='8.4'/></osm>")
    with pytest.raises(MapError, match="no lanelets"):
        load_lanelet_map(tmp_path / "empty.osm")
    (tmp_path / "html.osm").write_text("<html></html>")
    with pytest.raises(MapError, match="not <osm>"):
        load_lanelet_map(tmp_path / "html.osm")


@needs_maps
def test_a_scenario_file_routes_through_a_map_with_its_overlays(tmp_path):
    data = {"name": "ring", "map": {"file": str(MAPS / "autoware_validator_roundabout.osm"), "route": "18322:18479"},
            "gnss": [{"from": 20, "to": 40, "quality": 1, "hdop": 6.0}], "speed": [{"from": 0, "kmh": 8}],
            "start": {"s": 2.0}}
    path = tmp_path / "ring.yaml"
    path.write_text(yaml.safe_dump(data))
    sc = load_scenario(path)
    assert sc.name == "ring" and sc.start.s == 2.0 and sc.gnss_zones[0].quality == 1
    assert sc.hdmap.speed_limit.max() <= 8 / 3.6 + 1e-9
    for bad, match in (({"route": "18322-18479"}, "FROM_ID:TO_ID"), ({"route": "a:b"}, "must be integers"),
                       ({"file": str(tmp_path / "nope.osm")}, "no such file"), ({"colour": 1}, "unknown key")):
        path.write_text(yaml.safe_dump({**data, "map": {**data["map"], **bad}}))
        with pytest.raises(ScenarioError, match=match):
            load_scenario(path)


@needs_maps
def test_sim_drives_a_route_through_a_map_from_the_command_line():
    from typer.testing import CliRunner

    from hybridtrack.cli.main import app

    runner = CliRunner()
    out = runner.invoke(app, ["sim", "--map", str(MAPS / "autoware_validator_roundabout.osm"), "--route",
                              "18322:18479", "--tracker", "stanley-gps"])
    assert out.exit_code == 0, out.output
    assert "stanley-gps" in out.output
    out = runner.invoke(app, ["sim", "--map", str(MAPS / "autoware_validator_roundabout.osm"), "--route", "18322"])
    assert out.exit_code != 0 and "FROM_ID:TO_ID" in str(out.exception)
    out = runner.invoke(app, ["sim", "straight", "--map", str(MAPS / "autoware_validator_roundabout.osm")])
    assert out.exit_code != 0 and "not both" in str(out.exception)

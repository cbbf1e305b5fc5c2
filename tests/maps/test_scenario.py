import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from hybridtrack.errors import ScenarioError, UnknownNameError
from hybridtrack.maps.scenario import builtin_names, load_scenario

NINE = ["straight", "slight_curve", "steep_curve", "junctions", "roundabout", "intersection", "tunnel", "circuit",
        "shuttle"]


def test_the_nine_scenarios_are_built_in():
    assert builtin_names() == NINE


@pytest.mark.parametrize("name", NINE)
def test_every_builtin_loads_with_a_consistent_map(name):
    sc = load_scenario(name)
    hd = sc.hdmap
    assert sc.name == name and hd.length > 100
    assert np.all(hd.corridor_left > 0) and np.all(hd.corridor_right > 0)
    assert np.all(np.isfinite(hd.speed_limit)) and np.all(hd.speed_limit > 0)
    assert hd.boundaries


@pytest.mark.parametrize(("name", "radius"), [("slight_curve", 157.5), ("steep_curve", 53.0), ("roundabout", 14.0),
                                              ("circuit", 100.0)])
def test_sizes_follow_the_spec(name, radius):
    kappa = np.abs(load_scenario(name).hdmap.route.kappa)
    assert 1.0 / kappa.max() == pytest.approx(radius, rel=1e-3)


def test_scene_specifics():
    assert load_scenario("straight").hdmap.length == pytest.approx(200.0)
    assert load_scenario("junctions").hdmap.length == pytest.approx(300.0)
    tunnel = load_scenario("tunnel")
    inside = tunnel.hdmap.tags["tunnel"]
    assert np.ptp(tunnel.hdmap.route.s[inside]) == pytest.approx(250.0, abs=1.0)
    assert tunnel.gnss_zones[0].hdop > 3 and tunnel.gnss_zones[0].quality != 4
    circuit = load_scenario("circuit")
    assert circuit.hdmap.route.x[-1] == pytest.approx(circuit.hdmap.route.x[0], abs=0.05)  # a closed oval
    assert circuit.bank.max() > 0
    assert circuit.hdmap.speed_limit.max() * 3.6 == pytest.approx(100.0)
    inter = load_scenario("intersection")
    box = inter.hdmap.tags["intersection"]
    assert inter.hdmap.corridor_right[box].min() > inter.hdmap.corridor_right[~box].max()


def test_shuttle_chains_every_scene():
    sh = load_scenario("shuttle")
    assert sorted(p[0] for p in sh.parts) == sorted(NINE[:-1])
    total = sum(load_scenario(n).hdmap.length for n in NINE[:-1])
    assert sh.hdmap.length == pytest.approx(total, abs=0.5)
    # the tunnel's GNSS zone moved along with its part
    start = dict((p[0], p[1]) for p in sh.parts)["tunnel"]
    assert sh.gnss_zones[0].start == pytest.approx(start + 60.0)


def test_a_file_given_by_path_works_like_the_builtin(tmp_path):
    from importlib import resources

    src = resources.files("hybridtrack.maps") / "scenarios" / "steep_curve.yaml"
    dst = tmp_path / "my_road.yaml"
    dst.write_text(src.read_text())
    a, b = load_scenario("steep_curve"), load_scenario(str(dst))
    assert np.array_equal(a.hdmap.route.x, b.hdmap.route.x)
    assert b.source == str(dst)


def _write(tmp_path: Path, data: dict) -> str:
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    return str(p)


def _base() -> dict:
    return {"name": "t", "origin": {"lat": 35.7, "lon": 128.45, "heading_deg": 0.0},
            "lanes": {"width": 3.5}, "road": [{"type": "straight", "length": 50}],
            "speed": [{"from": 0, "kmh": 30}]}


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: d.pop("road"), r"key 'road': missing required key"),
        (lambda d: d.update(roads=[]), r"key 'roads': unknown key"),
        (lambda d: d["road"].append({"type": "arc", "radius": -5, "angle_deg": 10, "turn": "left"}),
         r"key 'road\[1\].radius': must be > 0, got -5"),
        (lambda d: d.update(road=[]), r"key 'road': .*the road is empty"),
        (lambda d: d["lanes"].update(same_direction=0), r"key 'lanes.same_direction': lane count must be at least 1"),
        (lambda d: d["road"][0].update(lenght=3), r"key 'road\[0\].lenght': unknown key"),
        (lambda d: d["origin"].pop("lat"), r"key 'origin.lat': missing required key"),
        (lambda d: d.update(tags=[{"from": 0, "to": 10, "tag": "bridge"}]), r"key 'tags\[0\].tag': must be one of"),
        (lambda d: d.update(gnss=[{"from": 10, "to": 5, "quality": 1, "hdop": 4}]),
         r"key 'gnss\[0\].to': must be greater than 'from'"),
        (lambda d: d["road"][0].update(type="spiral"), r"key 'road\[0\].type': must be one of"),
        # found by the deep fuzz profile: a road of 1.65e-159 m had no sample and ended in an IndexError
        (lambda d: d["road"][0].update(length=1.6520975655123504e-159),
         r"key 'road': is 1.652e-159 m long; a scenario's road is at least 1 m"),
    ],
)
def test_bad_scenario_files_are_refused_naming_file_key_and_problem(tmp_path, mutate, match):
    data = _base()
    mutate(data)
    path = _write(tmp_path, data)
    with pytest.raises(ScenarioError, match=match) as exc:
        load_scenario(path)
    assert path in str(exc.value)


def test_missing_unreadable_and_unknown(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(str(tmp_path / "absent.yaml"))
    (tmp_path / "x.yaml").write_text("name: [unclosed")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(str(tmp_path / "x.yaml"))
    with pytest.raises(UnknownNameError, match="valid scenarios: straight, slight_curve"):
        load_scenario("no_such_scene")


def test_base_scenario_is_valid(tmp_path):
    sc = load_scenario(_write(tmp_path, _base()))
    assert sc.hdmap.length == pytest.approx(50.0)
    assert sc.speed_at(10.0) == pytest.approx(30 / 3.6)
    assert math.isclose(sc.hdmap.route.yaw[0], 0.0)

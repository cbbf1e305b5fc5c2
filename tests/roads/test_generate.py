import math

import numpy as np
import pytest
import yaml

from hybridtrack.errors import HybridtrackError, UnknownNameError
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.roads import PROFILES, RoadGenerationError, generate_road, generate_roads
from hybridtrack.roads.generate import MAX_ARC


def _write(tmp_path, data):
    path = tmp_path / f"{data['name']}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_the_same_seed_gives_the_same_road_and_another_seed_another():
    assert generate_road(7, "mixed") == generate_road(7, "mixed")
    assert generate_road(7, "mixed") != generate_road(8, "mixed")
    assert generate_road(7, "mixed")["road"] != generate_road(7, "urban")["road"]


@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_every_profile_loads_and_keeps_to_its_distributions(tmp_path, profile):
    prof = PROFILES[profile]
    for seed in range(25):
        data = generate_road(seed, profile)
        sc = load_scenario(_write(tmp_path, data))  # every key checked by the scenario loader
        hd = sc.hdmap
        assert data["name"] == f"{profile}-{seed:05d}"
        lanes = data["lanes"]
        assert prof.lane_width[0] <= lanes["width"] <= prof.lane_width[1]
        assert 1 <= lanes["ego"] <= lanes["same_direction"] <= 3 and 0 <= lanes["opposing"] <= 2
        arcs = [s for s in data["road"] if s["type"] == "arc"]
        assert all(11.9 <= a["radius"] <= 400.1 for a in arcs)
        rings = [(t["from"], t["to"]) for t in data.get("tags", []) if t["tag"] == "roundabout"]
        boxes = [(t["from"], t["to"]) for t in data.get("tags", []) if t["tag"] in ("roundabout", "intersection")]
        s0 = 0.0
        for seg in data["road"]:  # a curve turns up to 180 degrees; only a roundabout's ring turns further
            length = seg["radius"] * math.radians(seg["angle_deg"]) if seg["type"] == "arc" else seg["length"]
            if seg["type"] == "arc" and seg["angle_deg"] > 180.0:
                assert any(a - 1e-6 <= s0 and s0 + length <= z + 1e-3 for a, z in rings)
            in_box = any(a - 1.0 <= s0 and s0 + length <= z + 1.0 for a, z in boxes)
            if seg["type"] == "arc" and not in_box:  # a curve, S-bend or hairpin: the profile's radii
                assert any(lo - 0.01 <= seg["radius"] <= hi + 0.01 for lo, hi in (prof.radius, prof.hairpin_radius))
                assert seg["angle_deg"] <= 180.0
            s0 += length
        assert all(a["radius"] * math.radians(a["angle_deg"]) <= MAX_ARC + 1.0 for a in arcs)
        # the speed limit keeps v^2 kappa within the road's budget on every curve (or at the 10 km/h floor)
        budget = float(data["description"].split("budget ")[1].split(" ")[0])
        demand = hd.speed_limit**2 * np.abs(hd.route.kappa)
        floor = (10 / 3.6) ** 2 * np.abs(hd.route.kappa)
        assert np.all((demand <= budget + 0.05) | (demand <= floor + 1e-9))
        assert hd.speed_limit.max() * 3.6 <= prof.speed_cap[1] + 1e-9
        assert hd.length >= prof.length[0]


def test_slow_downs_start_before_the_curves():
    data = generate_road(3, "mixed")
    speed = data["speed"]
    assert speed[0]["from"] == 0
    # every drop of the limit comes before the road curves there (the lead-in of a curve)
    from hybridtrack.maps import build_scenario

    hd = build_scenario(data, "test").hdmap
    for prev, z in zip(speed, speed[1:], strict=False):
        if z["kmh"] < prev["kmh"]:
            i = hd.index(z["from"])
            assert abs(hd.route.kappa[i]) < 1e-3 or z["kmh"] <= 25


def test_profiles_differ_as_documented():
    stats = {}
    for profile in PROFILES:
        roads = [generate_road(s, profile) for s in range(40)]
        radii = [a["radius"] for d in roads for a in d["road"] if a["type"] == "arc"]
        caps = [max(z["kmh"] for z in d["speed"]) for d in roads]
        tags = [t["tag"] for d in roads for t in d.get("tags", [])]
        stats[profile] = (np.median(radii), np.mean(caps), tags.count("junction") + tags.count("intersection"))
    assert stats["urban"][0] < stats["mixed"][0] < stats["rural"][0]
    assert stats["urban"][1] < stats["mixed"][1] < stats["rural"][1]
    assert stats["urban"][2] > stats["rural"][2]
    features = {t for s in range(40) for t in (z["tag"] for z in generate_road(s, "mixed").get("tags", []))}
    assert features == {"junction", "roundabout", "intersection", "tunnel"}


def test_tunnels_never_hold_a_roundabout_or_intersection():
    for seed in range(60):
        tags = generate_road(seed, "urban").get("tags", [])
        tunnels = [t for t in tags if t["tag"] == "tunnel"]
        boxes = [t for t in tags if t["tag"] in ("roundabout", "intersection")]
        for a in tunnels:
            assert all(b["to"] <= a["from"] or b["from"] >= a["to"] for b in boxes)


def test_generate_writes_drivable_files_and_is_deterministic(tmp_path):
    a = generate_roads(2, 1000, tmp_path / "a", "urban")
    b = generate_roads(2, 1000, tmp_path / "b", "urban")
    assert [p.name for p in a.written] == ["urban-01000.yaml", "urban-01001.yaml"]
    assert [p.read_text() for p in a.written] == [p.read_text() for p in b.written]


def test_an_undrivable_road_is_skipped_or_refused(tmp_path, monkeypatch):
    import hybridtrack.roads.generate as gen

    monkeypatch.setattr(gen, "check_drivable", lambda path: "footprint crossed the curb" if "00002" in str(path)
                        else None)
    made = gen.generate_roads(3, 1, tmp_path / "skip", "mixed", workers=1)
    assert [p.stem for p in made.written] == ["mixed-00001", "mixed-00003", "mixed-00004"]
    assert made.skipped == [("mixed-00002", "footprint crossed the curb")]
    assert sorted(p.stem for p in (tmp_path / "skip").iterdir()) == ["mixed-00001", "mixed-00003", "mixed-00004"]
    with pytest.raises(RoadGenerationError, match="road mixed-00002 is not drivable"):
        gen.generate_roads(3, 1, tmp_path / "strict", "mixed", strict=True, workers=1)
    assert sorted(p.stem for p in (tmp_path / "strict").iterdir()) == ["mixed-00001"]  # what came before it stays


def test_a_check_that_raises_leaves_only_the_roads_found_drivable_before_it(tmp_path, monkeypatch):
    import hybridtrack.roads.generate as gen

    def check(path):
        if "00004" in str(path):
            raise RoadGenerationError("the check itself broke")
        return "footprint crossed the curb" if "00002" in str(path) else None

    monkeypatch.setattr(gen, "check_drivable", check)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "mixed-00006.yaml").write_text("mine")  # a file of the user's, of a seed never reached
    with pytest.raises(RoadGenerationError, match="the check itself broke"):
        gen.generate_roads(6, 1, tmp_path / "out", "mixed", workers=1)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["mixed-00001.yaml", "mixed-00003.yaml",
                                                                   "mixed-00006.yaml"]
    with pytest.raises(RoadGenerationError, match="road mixed-00002 is not drivable"):  # the earlier road's error
        gen.generate_roads(6, 1, tmp_path / "strict", "mixed", strict=True, workers=1)
    assert (tmp_path / "out" / "mixed-00006.yaml").read_text() == "mine"


def test_checks_in_a_pool_give_the_files_of_checking_one_road_after_the_other(tmp_path):
    # road seed 1105 of the mixed profile is one the reference cannot drive
    one = generate_roads(2, 1104, tmp_path / "one", "mixed", workers=1)
    pool = generate_roads(2, 1104, tmp_path / "pool", "mixed", workers=2)
    assert [p.name for p in pool.written] == [p.name for p in one.written] == ["mixed-01104.yaml", "mixed-01106.yaml"]
    assert pool.skipped == one.skipped and [name for name, _ in pool.skipped] == ["mixed-01105"]
    assert [p.read_text() for p in pool.written] == [p.read_text() for p in one.written]
    assert sorted(p.name for p in (tmp_path / "pool").iterdir()) == ["mixed-01104.yaml", "mixed-01106.yaml"]


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"n": 0, "seed": 0}, "--n must be at least 1"),
    ({"n": 2, "seed": -5}, "--seed must be a non-negative integer"),
    ({"n": 1.5, "seed": 0}, "--n must be at least 1"),
])
def test_bad_counts_are_refused(tmp_path, kwargs, message):
    with pytest.raises(HybridtrackError, match=message):
        generate_roads(out=tmp_path, check=False, **kwargs)


def test_unknown_profile_names_the_valid_ones(tmp_path):
    with pytest.raises(UnknownNameError, match="mixed, urban, rural"):
        generate_roads(1, 0, tmp_path, "alpine")

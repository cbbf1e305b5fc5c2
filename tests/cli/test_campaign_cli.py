import json
import os
import shutil
from importlib import resources
from pathlib import Path

import pytest

from hybridtrack.campaign import run_campaign
from hybridtrack.campaign.runner import CampaignError
from hybridtrack.maps import load_scenario
from hybridtrack.trackers import SteeringCommand, make_tracker, register
from hybridtrack.trackers.registry import unregister
from tests.cli.test_cli import run_cli


def _builtin(name, folder):
    src = resources.files("hybridtrack.maps") / "scenarios" / f"{name}.yaml"
    dst = folder / f"{name}.yaml"
    dst.write_text(src.read_text())
    return dst


def test_roads_generate_writes_the_same_files_for_the_same_seed(tmp_path):
    run_cli("roads", "generate", "--n", "2", "--seed", "1000", "--out", str(tmp_path / "a"), "--profile", "urban")
    run_cli("roads", "generate", "--n", "2", "--seed", "1000", "--out", str(tmp_path / "b"), "--profile", "urban")
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == ["urban-01000.yaml", "urban-01001.yaml"]
    assert all((tmp_path / "a" / n).read_text() == (tmp_path / "b" / n).read_text() for n in names)
    out = tmp_path / "o.json"
    run_cli("sim", str(tmp_path / "a" / names[0]), "--tracker", "reference", "--json", str(out))
    assert json.loads(out.read_text())["success"] is True  # a generated road is drivable


@pytest.mark.parametrize(("args", "message"), [
    (("roads", "generate", "--n", "0", "--seed", "1", "--out", "{tmp}"), "--n must be at least 1"),
    (("roads", "generate", "--n", "2", "--seed", "-5", "--out", "{tmp}"), "--seed must be a non-negative integer"),
    (("roads", "generate", "--n", "2", "--seed", "1", "--out", "{tmp}", "--profile", "alpine"),
     "valid road profiles: mixed, urban, rural"),
    (("campaign", "{tmp}"), "holds no scenario files"),
    (("campaign", "{tmp}", "--generate", "3"), "not both"),
    (("campaign",), "give a folder of scenario files or --generate N"),
    (("campaign", "--generate", "0"), "--generate must be at least 1"),
    (("campaign", "--generate", "2", "--seed", "-1"), "--seed must be a non-negative integer"),
    (("campaign", "--generate", "2", "--workers", "0"), "--workers must be at least 1"),
    (("campaign", "--generate", "2", "--seeds", "0"), "--seeds must be at least 1"),
    (("campaign", "--generate", "2", "--tracker", "magic"), "valid trackers"),
    (("sim", "straight", "--seed", "-5"), "--seed must be a non-negative integer"),
    (("bench", "--workers", "0"), "--workers must be at least 1"),
])
def test_bad_campaign_input_is_a_clear_error(tmp_path, args, message):
    proc = run_cli(*(a.replace("{tmp}", str(tmp_path)) for a in args), check=False)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert message in " ".join(proc.stderr.split())
    assert "Traceback" not in proc.stderr + proc.stdout


@pytest.mark.slow
def test_campaign_on_a_folder_reports_broken_files_and_writes_json_and_plots(tmp_path):
    roads = tmp_path / "roads"
    roads.mkdir()
    _builtin("straight", roads)
    _builtin("junctions", roads)
    (roads / "broken.yaml").write_text("name: broken\nroad: [\n")
    out, report = tmp_path / "c.json", tmp_path / "report"
    proc = run_cli("campaign", str(roads), "--tracker", "pp-gps", "--tracker", "hybrid", "--json", str(out),
                   "--report", str(report))
    printed = " ".join(proc.stdout.split())
    assert "broken file" in printed and "not valid YAML" in printed
    data = json.loads(out.read_text())
    assert {(r["scenario"], r["tracker"]) for r in data["runs"]} == {
        (s, t) for s in ("straight", "junctions") for t in ("reference", "pp-gps", "hybrid")}
    s = data["summary"]
    for t in ("reference", "pp-gps", "hybrid"):
        assert {"runs", "successes", "success_rate", "wilson95"} <= set(s[t]) and s[t]["runs"] == 2
    assert s["hybrid"]["successes"] == 2 and s["best_single"]["hybrid"]["missed"] == []
    assert [b["file"] for b in s["broken_files"]] == [str(roads / "broken.yaml")]
    assert (report / "success_rates.png").stat().st_size > 10_000
    assert (report / "curvature_speed.png").stat().st_size > 10_000
    assert "Best single tracker bound" in proc.stdout and "Failure causes" in proc.stdout


class _Crash:
    name, rate_hz, needs = "crash-test", 10.0, frozenset()

    def reset(self, steer=0.0):
        pass

    def command(self, obs):
        if obs.t > 1.0:
            raise ZeroDivisionError("a bug in a user's tracker")
        return SteeringCommand(0.0, self.name)


def test_a_run_that_crashes_is_an_error_record_not_a_lost_run(tmp_path):
    register("crash-test")(lambda vehicle, hdmap: _Crash())
    try:
        f = _builtin("straight", tmp_path)
        out = run_campaign([f], ["reference", "crash-test", "pp-gps"], [0], workers=1)
    finally:
        unregister("crash-test")
    crash = next(r for r in out["runs"] if r["tracker"] == "crash-test")
    assert crash["success"] is False and crash["cause"] == "error"
    assert "ZeroDivisionError: a bug in a user's tracker" in crash["error"]
    assert "ZeroDivisionError: a bug in a user's tracker" in crash["shadow_error"]  # in the reference's shadow too
    assert out["summary"]["errors"] == 1 and out["summary"]["crash-test"]["errors"] == 1
    assert next(r for r in out["runs"] if r["tracker"] == "pp-gps")["success"] is True
    shutil.rmtree(tmp_path, ignore_errors=True)


def _dies_on(doomed):
    doomed_length = load_scenario(doomed).hdmap.length

    def factory(vehicle, hdmap):
        if hdmap.length == doomed_length:
            os._exit(3)  # a crash below Python: the worker process dies
        trk = make_tracker("pp-gps", vehicle, hdmap)
        trk.name = "dies-test"
        return trk
    return factory


def test_a_worker_that_dies_costs_only_its_own_drive(tmp_path):
    register("dies-test")(_dies_on("junctions"))  # (the pool's processes are forked: they have it too)
    try:
        files = [_builtin(n, tmp_path) for n in ("straight", "junctions", "slight_curve")]
        out = run_campaign(files, ["dies-test", "dies-test"], [0], workers=2)
    finally:
        unregister("dies-test")
    assert out["summary"]["trackers"] == ["reference", "dies-test"]  # named twice, run once
    by = {(r["scenario"], r["tracker"]): r for r in out["runs"]}
    assert len(by) == len(out["runs"]) == 6
    for t in ("reference", "dies-test"):
        assert "the worker process died" in by[("junctions", t)]["error"]
    for s in ("straight", "slight_curve"):
        assert by[(s, "reference")]["success"] and by[(s, "dies-test")]["success"]
    assert out["summary"]["errors"] == 2 and out["summary"]["not_drivable"] == []


def test_a_folder_of_files_that_do_not_load_is_an_error_naming_them(tmp_path):
    text = _builtin("straight", tmp_path).read_text()
    odd = tmp_path / "odd.yaml"
    odd.write_text(text + "\nspeed: [{from: {}, kmh: 30}]\n")  # a type the loader does not expect
    (tmp_path / "straight.yaml").unlink()
    (tmp_path / "cut.yaml").write_text("name: cut\nroad: [\n")
    with pytest.raises(CampaignError, match="no scenario file could be loaded") as info:
        run_campaign([odd, tmp_path / "cut.yaml"], ["pp-gps"], [0], workers=1)
    assert str(odd) in str(info.value) and "cut.yaml" in str(info.value)


def test_generated_roads_are_kept_where_the_json_names_them(tmp_path):
    out = tmp_path / "c.json"
    run_cli("campaign", "--generate", "1", "--seed", "0", "--profile", "urban", "--tracker", "pp-gps",
            "--json", str(out))
    runs = json.loads(out.read_text())["runs"]
    assert {r["tracker"] for r in runs} == {"reference", "pp-gps"}
    assert all(Path(r["file"]).is_file() and Path(r["file"]).parent == tmp_path / "c-roads" for r in runs)


def test_a_campaign_without_a_hybrid_or_a_single_tracker_prints_no_best_single_bound(tmp_path):
    from hybridtrack.cli.tables import campaign_tables

    f = _builtin("straight", tmp_path)
    for trackers in (["reference", "pp-gps"], ["reference", "hybrid"]):  # no hybrid; no single tracker
        plain = run_campaign([f], trackers, [0], workers=1)
        titles = [t.title for t in campaign_tables(plain["summary"], plain["summary"]["trackers"])]
        assert not any("Best single" in t for t in titles) and len(titles) == 2
    both = run_campaign([f], ["reference", "pp-gps", "hybrid"], [0], workers=1)
    titles = [t.title for t in campaign_tables(both["summary"], both["summary"]["trackers"])]
    assert any("Best single tracker bound: 1 drives where one of pp-gps succeeds" in t for t in titles)

import json
import subprocess
import sys

import pytest

from hybridtrack.metrics import METRIC_KEYS

NINE = ["straight", "slight_curve", "steep_curve", "junctions", "roundabout", "intersection", "tunnel", "circuit",
        "shuttle"]


def run_cli(*args, check=True):
    proc = subprocess.run([sys.executable, "-m", "hybridtrack.cli.main", *args], capture_output=True, text=True,
                          timeout=300)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def test_scenarios_lists_the_nine_names_one_a_line():
    assert run_cli("scenarios").stdout.split("\n")[:-1] == NINE


def test_sim_writes_every_json_key_and_a_plot(tmp_path):
    out, png = tmp_path / "out.json", tmp_path / "run.png"
    proc = run_cli("sim", "steep_curve", "--tracker", "reference", "--seed", "2", "--json", str(out),
                   "--plot", str(png))
    assert "steep_curve" in proc.stdout and "RMSE" in proc.stdout
    rec = json.loads(out.read_text())
    assert set(METRIC_KEYS) <= set(rec)
    assert rec["success"] is True and rec["seed"] == 2 and rec["failed_at_m"] is None
    assert all(isinstance(rec[k], int | float) for k in METRIC_KEYS if k not in ("scenario", "tracker", "success",
                                                                               "failed_at_m"))
    assert png.stat().st_size > 10_000


def test_sim_accepts_a_scenario_file(tmp_path):
    from importlib import resources

    path = tmp_path / "mine.yaml"
    path.write_text((resources.files("hybridtrack.maps") / "scenarios" / "straight.yaml").read_text())
    out = tmp_path / "o.json"
    run_cli("sim", str(path), "--json", str(out))
    assert json.loads(out.read_text())["scenario"] == "straight"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("sim", "nowhere"), "valid scenarios: straight, slight_curve"),
        (("sim", "straight", "--tracker", "magic"), "valid trackers: reference, pp-vision, pp-gps, stanley-gps"),
        (("sim", "/no/such/file.yaml"), "no such file"),
    ],
)
def test_bad_input_exits_nonzero_with_a_message_and_no_traceback(args, message):
    proc = run_cli(*args, check=False)
    assert proc.returncode != 0
    assert message in " ".join(proc.stderr.split())
    assert "Traceback" not in proc.stderr + proc.stdout


def test_broken_scenario_file_names_file_and_key(tmp_path):
    bad = tmp_path / "broken.yaml"
    bad.write_text("name: x\norigin: {lat: 35.7, lon: 128.4, heading_deg: 0}\nlanes: {width: 3.5, same_direction: 0}\n"
                   "road: [{type: straight, length: 50}]\nspeed: [{from: 0, kmh: 30}]\n")
    proc = run_cli("sim", str(bad), check=False)
    err = " ".join(proc.stderr.split())
    assert proc.returncode != 0 and "broken.yaml" in err and "lanes.same_direction" in err
    assert "Traceback" not in proc.stderr


def test_bench_json_and_plots(tmp_path):
    out = tmp_path / "bench.json"
    run_cli("bench", "--scenario", "straight", "--scenario", "intersection", "--tracker", "reference",
            "--json", str(out), "--plots", str(tmp_path / "plots"), "--workers", "2")
    runs = json.loads(out.read_text())["runs"]
    assert [(r["scenario"], r["tracker"]) for r in runs] == [("straight", "reference"), ("intersection", "reference")]
    assert all(r["success"] for r in runs)
    assert (tmp_path / "plots" / "intersection.png").exists()


def test_lanes_frame_then_process_gives_the_json_contract(tmp_path):
    png, out, pic = tmp_path / "frame.png", tmp_path / "lanes.json", tmp_path / "fig9.png"
    run_cli("lanes", "frame", "slight_curve", "--station", "80", "--out", str(png))
    proc = run_cli("lanes", "process", str(png), "--json", str(out), "--plot", str(pic))
    assert "lane reliability 1" in proc.stdout
    rec = json.loads(out.read_text())
    assert len(rec["path"]) == 31 and all(len(p) == 2 for p in rec["path"])
    assert rec["lane_reliability"] == 1
    assert {lane["label"] for lane in rec["lanes"]} == {1, 2, 3, 4}
    assert all({"label", "degree", "variance", "pixels"} <= set(lane) for lane in rec["lanes"])
    assert pic.stat().st_size > 10_000


def test_lanes_bench_json(tmp_path):
    out = tmp_path / "lb.json"
    run_cli("lanes", "bench", "--frames", "40", "--json", str(out))
    rec = json.loads(out.read_text())
    assert rec["frames"] >= 35 and 0 < rec["median_ms"] <= rec["p99_ms"]
    assert set(rec["stages"]) >= {"ipm", "erosion", "extract", "fit_select", "path", "step"}


@pytest.mark.parametrize("content", [None, "not a png"])
def test_lanes_process_bad_file_exits_nonzero_without_traceback(tmp_path, content):
    path = tmp_path / "x.png"
    if content is not None:
        path.write_text(content)
    proc = run_cli("lanes", "process", str(path), check=False)
    assert proc.returncode != 0 and "label image" in proc.stderr and "Traceback" not in proc.stderr


def test_bench_over_seeds_reports_every_run(tmp_path):
    out = tmp_path / "seeds.json"
    proc = run_cli("bench", "--scenario", "straight", "--tracker", "reference", "--seeds", "2", "--json", str(out))
    assert "2/2" in proc.stdout
    assert [r["seed"] for r in json.loads(out.read_text())["runs"]] == [0, 1]
    # stderr is no terminal here (as in a log file): the bar, which rich does not draw there, writes lines
    assert "bench: 1/2 after" in proc.stderr and "bench: 2/2 after" in proc.stderr


def test_lanes_render_eval_and_process_a_camera_image(tmp_path):
    root = tmp_path / "culane"
    proc = run_cli("lanes", "render", str(root), "--frames", "6", "--scale", "5")
    assert "6 frames of 328 x 118 px" in proc.stdout
    listing = (root / "list" / "test_gt.txt").read_text().split("\n")
    assert len([line for line in listing if line]) == 6 and listing[0].startswith("/synthetic/00000_straight.jpg")
    out = tmp_path / "eval.json"
    run_cli("lanes", "eval", "--data", str(root), "--json", str(out))
    rec = json.loads(out.read_text())
    assert {"f1", "precision", "recall", "infer_ms_median"} <= set(rec) and rec["frames"] == 6
    assert 0.0 <= rec["f1"] <= 1.0
    lanes = tmp_path / "lanes.json"
    run_cli("lanes", "process", str(root / "synthetic" / "00000_straight.jpg"), "--enet", "--json", str(lanes))
    assert json.loads(lanes.read_text())["lane_reliability"] in (0, 1)
    bad = run_cli("lanes", "eval", "--model", str(tmp_path / "none.onnx"), check=False)
    assert bad.returncode == 2 and "no such file" in bad.stderr and "Traceback" not in bad.stderr


def test_bench_compares_hybrid_with_hybrid_paper(tmp_path):
    out = tmp_path / "cmp.json"
    proc = run_cli("bench", "--scenario", "junctions", "--tracker", "hybrid", "--tracker", "hybrid-paper",
                   "--json", str(out))
    assert "hybrid against hybrid-paper" in proc.stdout
    result = json.loads(out.read_text())
    (row,) = result["comparison"]
    runs = {r["tracker"]: r for r in result["runs"]}
    assert row["scenario"] == "junctions" and row["seeds"] == [0]
    assert row["rmse_steer_diff_deg"] == runs["hybrid"]["rmse_steer_deg"] - runs["hybrid-paper"]["rmse_steer_deg"]


@pytest.mark.parametrize("module", ["hybridtrack", "hybridtrack.cli"])
def test_the_command_runs_as_a_module(module):
    proc = subprocess.run([sys.executable, "-m", module, "scenarios"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split("\n")[:-1] == NINE

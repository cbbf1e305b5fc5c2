"""The three scripts of examples/ run as a user runs them (each at most 40 lines)."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.cli.test_cli import run_cli

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(script, *args):
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True,
                          timeout=300, cwd=EXAMPLES.parent)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


@pytest.mark.parametrize("script", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_each_example_is_short(script):
    assert len((EXAMPLES / script).read_text().splitlines()) <= 40


def test_pure_pursuit_and_stanley_track_a_hand_made_path():
    out = _run("track_a_path.py")
    worst = {m[0]: float(m[1]) for m in re.findall(r"(\S+): largest distance to the path ([\d.]+) m", out)}
    assert set(worst) == {"pure-pursuit", "stanley"}
    assert all(w < 1.5 for w in worst.values()), out  # it started 0.5 m off; a lane is 3.5 m wide


def test_the_hybrid_runs_on_a_real_nmea_log_and_label_images(shared_data):
    out = _run("hybrid_from_nmea.py", str(shared_data / "nmea" / "nmea-rtk.log"))
    assert out.startswith("122 fixes, 0 lines rejected")
    assert "GGA quality 2" in out and "gps=0" in out  # DGPS: not reliable, pp-vision
    # RTK fixed: reliable; no lanes on a simple road: Table 3's pp-gps row, filled by stanley-plus in hybrid
    assert re.search(r"stanley-gps \(gps=1 map=0 lane=0 \(stanley-gps in pp-gps's row\).*GGA quality 4", out)


def test_a_user_tracker_runs_in_the_bench_by_its_path(tmp_path):
    spec = f"{EXAMPLES / 'my_tracker.py'}:make_tracker"
    run_cli("bench", "--scenario", "slight_curve", "--tracker", spec, "--json", str(tmp_path / "b.json"))
    runs = {r["tracker"]: r for r in json.loads((tmp_path / "b.json").read_text())["runs"]}
    assert set(runs) == {spec}
    assert runs[spec]["success"] is True and runs[spec]["rmse_steer_shadow_deg"] is not None


def test_a_tracker_path_that_does_not_import_is_a_clear_error():
    proc = run_cli("sim", "straight", "--tracker", "no_such_pkg.trackers:make", check=False)
    assert proc.returncode == 2 and "does not import" in proc.stderr and "Traceback" not in proc.stderr

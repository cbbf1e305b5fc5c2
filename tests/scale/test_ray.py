"""Campaigns through Ray give the same JSON as the local process pool: a Ray head is started on
127.0.0.1 here, joined with ``address``, and stopped at the end."""

import json
import os
import secrets
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from hybridtrack.campaign.faults import run_faults
from hybridtrack.campaign.runner import run_campaign
from hybridtrack.scale import ExecutorError, make_executor

ray = pytest.importorskip("ray", reason="Ray is not installed (pip install 'hybridtrack[ray]')")
TIMING = {"step_time_us_median", "perception_ms_median"}  # wall-clock figures: not a result


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ray_head():
    """A Ray head of 2 CPUs on a free port, with a token of its own (Ray's token authentication:
    the head and this process share it through the environment, nothing is written to ~/.ray)."""
    exe = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")
    if exe is None:
        pytest.skip("the ray command is not installed next to this Python")
    port = _free_port()
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("RAY_AUTH_MODE", "token")
        mp.setenv("RAY_AUTH_TOKEN", secrets.token_hex(32))
        start = [exe, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}", "--num-cpus=2",
                 "--include-dashboard=false", "--disable-usage-stats"]
        proc = subprocess.run(start, capture_output=True, text=True, timeout=180, env=os.environ.copy())
        assert proc.returncode == 0, proc.stdout + proc.stderr
        try:
            yield f"127.0.0.1:{port}"
        finally:
            subprocess.run([exe, "stop", "--force"], capture_output=True, text=True, timeout=120,
                           env=os.environ.copy())


def _runs(result) -> str:
    return json.dumps([{k: v for k, v in r.items() if k not in TIMING} for r in result["runs"]], sort_keys=True)


def _cli(args: list[str]) -> None:
    """hybridtrack in a fresh process, which reads the head's token from the environment on importing Ray."""
    exe = Path(sys.executable).parent / "hybridtrack"
    proc = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=600, env=os.environ.copy())
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]


def test_a_fault_campaign_and_a_campaign_through_a_ray_cluster_equal_the_local_pools(ray_head, tmp_path):
    trackers = ["pp-gps", "hybrid"]
    local = run_faults(["straight", "junctions"], trackers, runs=2, seed=11, executor="local", workers=2)
    _cli(["faults", "--scenario", "straight", "--scenario", "junctions", "--runs", "2", "--seed", "11",
          "--tracker", "pp-gps", "--tracker", "hybrid", "--executor", "ray", "--address", ray_head,
          "--json", str(tmp_path / "faults.json")])
    on_ray = json.loads((tmp_path / "faults.json").read_text())
    assert _runs(on_ray) == _runs(local)
    assert json.dumps(on_ray["summary"], sort_keys=True) == json.dumps(local["summary"], sort_keys=True)

    _cli(["campaign", "--generate", "1", "--seed", "3", "--tracker", "pp-gps", "--tracker", "hybrid", "--seeds", "2",
          "--executor", "ray", "--address", ray_head, "--json", str(tmp_path / "c.json")])
    camp_ray = json.loads((tmp_path / "c.json").read_text())
    files = sorted((tmp_path / "c-roads").glob("*.yaml"))
    camp_local = run_campaign(files, trackers, [0, 1], workers=2)
    assert len(camp_ray["runs"]) == 6 and _runs(camp_ray) == _runs(camp_local)


def test_an_address_without_ray_or_an_unknown_executor_is_refused():
    with pytest.raises(ExecutorError, match="needs --executor ray"):
        make_executor("local", 2, "127.0.0.1:6379")
    with pytest.raises(ExecutorError, match="unknown executor 'spark'"):
        make_executor("spark")
    with pytest.raises(ExecutorError, match="--workers must be at least 1"):
        make_executor("local", 0)

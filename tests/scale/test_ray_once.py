"""``campaign --generate --executor ray`` starts one local Ray instance for the roads' checks and the
drives (it used to start and stop one for each)."""

import json

import pytest
from typer.testing import CliRunner

from hybridtrack.cli.main import app

ray = pytest.importorskip("ray", reason="Ray is not installed (pip install 'hybridtrack[ray]')")


def test_a_generated_campaign_on_ray_starts_ray_once(monkeypatch, tmp_path):
    starts = []
    init = ray.init

    def counted(*args, **kwargs):
        starts.append(kwargs.get("address"))
        return init(*args, **kwargs)

    monkeypatch.setattr(ray, "init", counted)
    out = tmp_path / "c.json"
    res = CliRunner().invoke(app, ["campaign", "--generate", "1", "--seed", "3", "--tracker", "pp-gps", "--seeds", "1",
                                   "--executor", "ray", "--workers", "1", "--json", str(out)])
    assert res.exit_code == 0, res.output
    assert starts == [None]  # one local instance, no address
    assert not ray.is_initialized()  # and it is shut down at the end
    runs = json.loads(out.read_text())["runs"]
    assert [r["tracker"] for r in runs] == ["reference", "pp-gps"]

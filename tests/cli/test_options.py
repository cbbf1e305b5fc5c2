"""Every command-line count, seed, port and file: out of range or missing is a clear error naming it."""

import pytest
from typer.testing import CliRunner

from hybridtrack.cli.main import app
from hybridtrack.errors import HybridtrackError

BAD = [
    (["sim", "straight", "--seed", "-5"], "--seed"),
    (["bench", "--scenario", "straight", "--seed", "-1"], "--seed"),
    (["bench", "--scenario", "straight", "--seeds", "0"], "--seeds"),
    (["bench", "--scenario", "straight", "--workers", "0"], "--workers"),
    (["campaign", "--generate", "2", "--seed", "0", "--seeds", "0"], "--seeds"),
    (["campaign", "--generate", "2", "--seed", "0", "--workers", "0"], "--workers"),
    (["campaign", "--generate", "0", "--seed", "0"], "--generate"),
    (["campaign", "--generate", "2", "--seed", "-3"], "--seed"),
    (["roads", "generate", "--n", "0", "--seed", "0", "--out", "OUT"], "--n"),
    (["roads", "generate", "--n", "2", "--seed", "-1", "--out", "OUT"], "--seed"),
    (["lanes", "bench", "--frames", "0"], "--frames"),
    (["sim", "no_such_file.yaml"], "no such file"),
    (["sim", "no_such_scene"], "unknown scenario"),
    (["bench", "--scenario", "straight", "--tracker", "nope"], "unknown tracker"),
    (["lanes", "process", "no_such.png"], "no_such.png"),
    (["replay", "no_such_bag"], "no such file"),
    (["sim", "straight", "--live", "--live-port", "0"], "--live-port"),
    (["sim", "straight", "--live", "--live-rate", "-1"], "--live-rate"),
    (["sim", "--map", "no_such.osm", "--route", "1:2"], "no such file"),
    (["maps", "export", "straight", "--osm", "/proc/no/such/dir/x.osm"], ""),
]


@pytest.mark.parametrize(("args", "names"), BAD, ids=[" ".join(a[:3]) + " " + n for a, n in BAD])
def test_an_out_of_range_option_is_a_clear_error(args, names, tmp_path):
    args = [str(tmp_path / "roads") if a == "OUT" else a for a in args]
    out = CliRunner().invoke(app, args)
    assert out.exit_code != 0
    exc = out.exception
    assert isinstance(exc, HybridtrackError | OSError | SystemExit), repr(exc)
    if names and not isinstance(exc, SystemExit):
        assert names in str(exc), str(exc)

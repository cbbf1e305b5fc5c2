"""Trackers by name: built-ins, @register, entry points of installed packages, import paths."""

import sys
import textwrap

import pytest

from hybridtrack.errors import PluginError, UnknownNameError
from hybridtrack.maps import load_scenario
from hybridtrack.observer import Hybrid
from hybridtrack.trackers import SteeringCommand, make_tracker, register, tracker_names
from hybridtrack.trackers.registry import BUILTINS, reload_plugins, unregister
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

HD = load_scenario("straight").hdmap


class _Fixed:
    name, rate_hz, needs = "fixed", 10.0, frozenset()

    def __init__(self, steer=0.0):
        self.steer = steer

    def reset(self, steer=0.0):
        pass

    def command(self, obs):
        return SteeringCommand(self.steer, self.name)


def test_every_builtin_is_made_from_a_vehicle_and_a_map():
    assert tracker_names()[:10] == list(BUILTINS) == ["reference", "pp-vision", "pp-gps", "stanley-gps",
                                                     "hybrid-paper", "hybrid", "stanley-plus", "pp-plus",
                                                     "pp-plus-vision", "mpc-gps"]
    for name in BUILTINS:
        t = make_tracker(name, CAR, HD)
        assert t.name == name and t.rate_hz > 0
    assert isinstance(make_tracker("hybrid", CAR, HD), Hybrid)
    assert make_tracker("pp-vision", CAR, None).name == "pp-vision"  # the vision tracker needs no map


def test_registered_factories_get_the_vehicle_the_map_and_their_parameters():
    seen = {}

    @register("fixed-test")
    def factory(vehicle, hdmap, steer=0.0):
        seen.update(vehicle=vehicle, hdmap=hdmap)
        return _Fixed(steer)

    try:
        assert "fixed-test" in tracker_names()
        assert make_tracker("fixed-test", CAR, HD, steer=0.1).command(None).steer == 0.1
        assert seen == {"vehicle": CAR, "hdmap": HD}
    finally:
        unregister("fixed-test")
    with pytest.raises(UnknownNameError, match="fixed-test"):
        make_tracker("fixed-test", CAR, HD)
    with pytest.raises(PluginError, match="is a built-in"):
        register("hybrid")


def _plugin_file(folder, body):
    path = folder / "user_tracker.py"
    path.write_text(textwrap.dedent(body))
    return path


def test_a_factory_by_import_path_module_or_file(tmp_path, monkeypatch):
    body = """
        from hybridtrack.trackers import SteeringCommand
        class Mine:
            name, rate_hz, needs = "mine", 20.0, frozenset()
            def reset(self, steer=0.0): pass
            def command(self, obs): return SteeringCommand(0.0, self.name)
        def make(vehicle, hdmap): return Mine()
    """
    path = _plugin_file(tmp_path, body)
    assert make_tracker(f"{path}:make", CAR, HD).name == "mine"
    monkeypatch.syspath_prepend(str(tmp_path))
    assert make_tracker("user_tracker:make", CAR, HD).rate_hz == 20.0


@pytest.mark.parametrize(("spec", "body", "match"), [
    ("no_such_module_xyz:make", None, "does not import"),
    ("{path}:missing", "def make(vehicle, hdmap): pass\n", "has no callable 'missing'"),
    ("{path}:make", "raise RuntimeError('broken plugin')\n", "does not import .*RuntimeError: broken plugin"),
    ("{path}:make", "def make(vehicle, hdmap): raise ValueError('bad map')\n", "factory raised ValueError: bad map"),
    ("{path}:make", "def make(vehicle, hdmap): return 42\n", "lacks command, reset, rate_hz, needs"),
    ("nofile.py:make", None, "no such file"),
    ("{path}:make", "class T:\n    name, rate_hz, needs = 't', 0.0, frozenset()\n    def reset(self, steer=0.0): pass\n"
                    "    def command(self, obs): pass\ndef make(vehicle, hdmap): return T()\n", "rate_hz must be"),
    ("{path}:make", "class T:\n    name, rate_hz, needs = 't', 10.0, 'gnss'\n    def reset(self, steer=0.0): pass\n"
                    "    def command(self, obs): pass\ndef make(vehicle, hdmap): return T()\n", "needs must be"),
])
def test_a_factory_that_does_not_load_or_build_is_a_plugin_error(tmp_path, spec, body, match):
    path = _plugin_file(tmp_path, body) if body else tmp_path / "absent.py"
    with pytest.raises(PluginError, match=match):
        make_tracker(spec.format(path=path), CAR, HD)


def test_installed_entry_points_add_trackers_by_name(tmp_path, monkeypatch):
    """A package installed with ``[project.entry-points."hybridtrack.trackers"]``: here its
    metadata written by hand on sys.path, as pip would."""
    (tmp_path / "ep_plugin.py").write_text(textwrap.dedent("""
        from hybridtrack.trackers import SteeringCommand
        class Ep:
            name, rate_hz, needs = "ep-tracker", 10.0, frozenset()
            def reset(self, steer=0.0): pass
            def command(self, obs): return SteeringCommand(0.0, self.name)
        def make(vehicle, hdmap): return Ep()
    """))
    (tmp_path / "ep_broken.py").write_text("raise ImportError('a dependency is missing')\n")
    info = tmp_path / "ep_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ep-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[hybridtrack.trackers]\nep-tracker = ep_plugin:make\n"
                                           "ep-broken = ep_broken:make\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    reload_plugins()
    try:
        assert {"ep-tracker", "ep-broken"} <= set(tracker_names())
        assert make_tracker("ep-tracker", CAR, HD).name == "ep-tracker"
        with pytest.raises(PluginError, match="entry point ep_broken:make does not load.*dependency is missing"):
            make_tracker("ep-broken", CAR, HD)
    finally:
        monkeypatch.undo()
        sys.modules.pop("ep_plugin", None)
        reload_plugins()
    assert "ep-tracker" not in tracker_names()


def test_a_plugin_file_that_fails_to_load_fails_again_not_half_loaded(tmp_path):
    path = _plugin_file(tmp_path, "def make(vehicle, hdmap): pass\nraise RuntimeError('half way')\n")
    for _ in range(2):
        with pytest.raises(PluginError, match="half way"):
            make_tracker(f"{path}:make", CAR, HD)


def test_a_driving_tracker_that_crashes_or_returns_no_command_is_a_plugin_error_naming_it():
    from hybridtrack.sim import simulate

    class Crashes(_Fixed):
        def command(self, obs):
            raise KeyError("bug")

    class ReturnsNothing(_Fixed):
        def command(self, obs):
            return None

    with pytest.raises(PluginError, match="'fixed' raised KeyError"):
        simulate("straight", Crashes())
    with pytest.raises(PluginError, match="returned NoneType, not a SteeringCommand"):
        simulate("straight", ReturnsNothing())
    from hybridtrack.sim import Simulator

    sim = Simulator("straight", Crashes())
    with pytest.raises(PluginError):
        while sim.step():
            pass
    ticks = len(sim.result().t)
    assert not sim.step() and len(sim.result().t) == ticks  # a crashed run is over, not resumed half-done
    assert not sim.result().success and "raised PluginError" in sim.result().failure_reason


def test_an_unknown_name_raised_in_a_worker_reaches_the_parent():
    import pickle

    err = pickle.loads(pickle.dumps(UnknownNameError("tracker", "nope", ["a", "b"])))
    assert isinstance(err, UnknownNameError) and err.name == "nope" and "valid trackers: a, b" in str(err)

"""Trackers by name: the built-ins, trackers registered in this process, installed plugins, and
factories named by their import path.

A factory is a callable ``factory(vehicle, hdmap, **params) -> Tracker``. A name resolves, in
this order, to

1. a built-in (SPEC section 10: ``reference``, ``pp-vision``, ``pp-gps``, ``stanley-gps``,
   ``hybrid-paper``, ``hybrid``), named here by its import path and imported on first use (the
   registry imports no tracker module, so ``hybridtrack.observer`` may build on the trackers
   without an import circle);
2. a factory registered with ``@register("name")`` in this process;
3. an entry point of the group ``hybridtrack.trackers`` of an installed package
   (``[project.entry-points."hybridtrack.trackers"] my-tracker = "my_pkg.trackers:make"``), which
   is how a plugin reaches ``hybridtrack sim``, ``bench`` and ``campaign``;
4. ``package.module:factory`` or ``path/to/file.py:factory``.

Examples
--------
>>> from hybridtrack.maps import build_scenario
>>> from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as car
>>> road = build_scenario({"name": "r", "origin": {"lat": 35.7, "lon": 128.45, "heading_deg": 0},
...                        "lanes": {"width": 3.5, "same_direction": 1, "opposing": 1, "ego": 1},
...                        "road": [{"type": "straight", "length": 100}], "speed": [{"from": 0, "kmh": 30}]})
>>> make_tracker("stanley-gps", car, road.hdmap).name
'stanley-gps'
>>> tracker_names()[:3]
['reference', 'pp-vision', 'pp-gps']
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import sys
from collections.abc import Callable
from importlib.metadata import entry_points
from pathlib import Path
from typing import TYPE_CHECKING

from hybridtrack.errors import HybridtrackError, PluginError, UnknownNameError

if TYPE_CHECKING:
    from hybridtrack.maps.hdmap import HDMap
    from hybridtrack.trackers.base import Tracker
    from hybridtrack.vehicle.params import VehicleParams

TrackerFactory = Callable[..., "Tracker"]
ENTRY_POINT_GROUP = "hybridtrack.trackers"
BUILTINS = {  # SPEC section 10, in its order
    "reference": "hybridtrack.trackers.reference:make_reference",
    "pp-vision": "hybridtrack.trackers.pure_pursuit:make_pp_vision",
    "pp-gps": "hybridtrack.trackers.pure_pursuit:make_pp_gps",
    "stanley-gps": "hybridtrack.trackers.stanley:make_stanley_gps",
    "hybrid-paper": "hybridtrack.observer.hybrid:make_hybrid_paper",
    "hybrid": "hybridtrack.observer.hybrid:make_hybrid",
    "stanley-plus": "hybridtrack.trackers.stanley_plus:make_stanley_plus",  # beyond the paper (docs/trackers.md)
    "pp-plus": "hybridtrack.trackers.pp_plus:make_pp_plus",  # beyond the paper: adapted look-ahead, GPS path
    "pp-plus-vision": "hybridtrack.trackers.pp_plus:make_pp_plus_vision",  # the same on the vision path
    "mpc-gps": "hybridtrack.trackers.mpc:make_mpc_gps",  # beyond the paper: Autoware-style lateral MPC (OSQP)
}
_REGISTERED: dict[str, TrackerFactory] = {}
_plugins: dict | None = None  # name -> entry point, read once


def register(name: str) -> Callable[[TrackerFactory], TrackerFactory]:
    """Decorator: make ``factory(vehicle, hdmap, **params)`` available as ``name`` in this process
    (a built-in name cannot be taken)."""
    if not isinstance(name, str) or not name or ":" in name:
        raise PluginError(f"a tracker name must be a non-empty string without ':', got {name!r}")
    if name in BUILTINS:
        raise PluginError(f"tracker name {name!r} is a built-in; register yours under another name")

    def deco(factory: TrackerFactory) -> TrackerFactory:
        if not callable(factory):
            raise PluginError(f"tracker {name!r}: the factory must be callable, got {type(factory).__name__}")
        _REGISTERED[name] = factory
        return factory

    return deco


def unregister(name: str) -> None:
    """Forget a tracker registered with ``register`` (a name never registered: nothing happens)."""
    _REGISTERED.pop(name, None)


def reload_plugins() -> None:
    """Read the installed entry points again (they are read once, on first use: after installing
    a plugin into a running process)."""
    global _plugins
    _plugins = None


def _entry_points() -> dict:
    global _plugins
    if _plugins is None:
        _plugins = {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name not in BUILTINS}
    return _plugins


def tracker_names() -> list[str]:
    """The built-ins in the SPEC's order, then those registered here, then the installed plugins."""
    return [*BUILTINS, *(n for n in _REGISTERED if n not in BUILTINS),
            *(n for n in sorted(_entry_points()) if n not in _REGISTERED)]


def _from_path(spec: str) -> TrackerFactory:
    """``package.module:factory`` or ``path/to/file.py:factory``."""
    target, _, attr = spec.rpartition(":")
    if not target or not attr:
        raise PluginError(f"tracker {spec!r}: a factory path is 'package.module:factory' or 'file.py:factory'")
    try:
        if target.endswith(".py"):
            path = Path(target)
            if not path.is_file():
                raise PluginError(f"tracker {spec!r}: no such file {target}")
            name = f"hybridtrack_plugin_{path.stem}"
            module = sys.modules.get(name)
            if module is None or getattr(module, "__file__", None) != str(path.resolve()):
                loader = importlib.util.spec_from_file_location(name, path.resolve())
                module = importlib.util.module_from_spec(loader)
                sys.modules[name] = module  # (before running it: dataclasses and pickling look it up)
                try:
                    loader.loader.exec_module(module)
                except BaseException:
                    del sys.modules[name]  # a half-loaded module is not a plugin
                    raise
        else:
            module = importlib.import_module(target)
    except PluginError:
        raise
    except Exception as exc:  # anything the user's module raises while importing
        raise PluginError(f"tracker {spec!r}: {target} does not import ({type(exc).__name__}: {exc})") from exc
    factory = getattr(module, attr, None)
    if not callable(factory):
        raise PluginError(f"tracker {spec!r}: {target} has no callable {attr!r}")
    return factory


def resolve(name: str) -> TrackerFactory:
    """The factory a tracker name stands for; UnknownNameError or PluginError naming the problem."""
    if not isinstance(name, str):
        raise PluginError(f"a tracker name must be a string, got {type(name).__name__}")
    if name in BUILTINS:
        return _from_path(BUILTINS[name])
    if name in _REGISTERED:
        return _REGISTERED[name]
    plugin = _entry_points().get(name)
    if plugin is not None:
        try:
            factory = plugin.load()
        except Exception as exc:
            raise PluginError(f"tracker {name!r}: entry point {plugin.value} does not load "
                              f"({type(exc).__name__}: {exc})") from exc
        if not callable(factory):
            raise PluginError(f"tracker {name!r}: entry point {plugin.value} is not callable")
        return factory
    if ":" in name:
        return _from_path(name)
    raise UnknownNameError("tracker", name, tracker_names())


def make_tracker(name: str, vehicle: VehicleParams, hdmap: HDMap | None, **params) -> Tracker:
    """A tracker built by the factory ``name`` resolves to, for this vehicle and map; ``params``
    go to the factory. A factory that raises or returns something that is not a tracker is a
    PluginError naming it."""
    factory = resolve(name)
    try:
        tracker = factory(vehicle, hdmap, **params)
    except HybridtrackError:
        raise  # already names the problem (a GPS tracker without a map ...)
    except Exception as exc:
        raise PluginError(f"tracker {name!r}: its factory raised {type(exc).__name__}: {exc}") from exc
    missing = [a for a in ("command", "reset", "rate_hz", "needs") if not hasattr(tracker, a)]
    if missing:
        raise PluginError(f"tracker {name!r}: its factory returned {type(tracker).__name__}, "
                          f"which lacks {', '.join(missing)} (see hybridtrack.trackers.Tracker)")
    rate = tracker.rate_hz
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (math.isfinite(rate) and rate > 0):
        raise PluginError(f"tracker {name!r}: rate_hz must be a positive number of Hz, got {rate!r}")
    if not isinstance(tracker.needs, (set, frozenset)) or not all(isinstance(n, str) for n in tracker.needs):
        raise PluginError(f"tracker {name!r}: needs must be a set of sensor names, got {tracker.needs!r}")
    return tracker

"""The one interface every tracker (and the observer) implements, and the open tracker registry.

A tracker turns an ``Observation`` (time-stamped sensor data plus the map) into a
``SteeringCommand`` (a road-wheel angle, or "no command" with the reason). Its state (filters,
previous steering) is explicit and ``reset`` puts it back, optionally at a given steering
angle for a bumpless handover.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, Protocol

from hybridtrack.errors import UnknownNameError

if TYPE_CHECKING:
    from hybridtrack.maps.scenario import Scenario
    from hybridtrack.sensors.imu import ImuSample
    from hybridtrack.sensors.nmea import GnssFix
    from hybridtrack.vehicle.params import VehicleParams
    from hybridtrack.vehicle.state import VehicleState


@dataclass(frozen=True)
class Observation:
    """What the control computer knows at time t; every measurement carries its own stamp."""

    t: float  # [s] now
    speed: float  # [m/s] wheel speed from the vehicle bus
    gnss: GnssFix | None = None  # latest parsed fix (stamp = measurement time)
    imu: ImuSample | None = None  # latest IMU sample
    lanes: object | None = None  # latest lane-pipeline output (see hybridtrack.lanes)
    truth: VehicleState | None = None  # privileged true state: only the reference driver reads it
    last_steer: float = 0.0  # [rad] the command sent in the previous cycle


class SteeringCommand(NamedTuple):  # a tuple: made every cycle, several times faster than a frozen dataclass
    steer: float | None  # [rad] road-wheel angle, None = no command this cycle
    source: str = ""  # the tracker that produced it (the observer names the one it chose)
    reason: str = ""  # why there is no command, or why this tracker was chosen

    @property
    def ok(self) -> bool:
        return self.steer is not None


class Tracker(Protocol):
    name: str
    rate_hz: float  # [Hz] its control rate
    needs: frozenset[str]  # sensors it reads: "gnss", "imu", "camera", "truth"

    def reset(self, steer: float = 0.0) -> None: ...

    def command(self, obs: Observation) -> SteeringCommand: ...


TrackerFactory = Callable[["VehicleParams", "Scenario"], Tracker]
_REGISTRY: dict[str, TrackerFactory] = {}


def register(name: str) -> Callable[[TrackerFactory], TrackerFactory]:
    """Decorator: add a tracker factory under ``name`` (the next trackers only add entries)."""

    def deco(factory: TrackerFactory) -> TrackerFactory:
        _REGISTRY[name] = factory
        return factory

    return deco


ORDER = ("reference", "pp-vision", "pp-gps", "stanley-gps", "hybrid-paper", "hybrid")  # SPEC section 10


def tracker_names() -> list[str]:
    """Registered trackers: the SPEC's in its order, then any others in registration order."""
    _load_builtins()
    return sorted(_REGISTRY, key=lambda n: ORDER.index(n) if n in ORDER else len(ORDER))


def make_tracker(name: str, params: VehicleParams, scenario: Scenario) -> Tracker:
    _load_builtins()
    if name not in _REGISTRY:
        raise UnknownNameError("tracker", name, tracker_names())
    return _REGISTRY[name](params, scenario)


def _load_builtins() -> None:
    # importing the modules registers their trackers
    from hybridtrack.observer import hybrid  # noqa: F401
    from hybridtrack.trackers import pure_pursuit, reference, stanley  # noqa: F401

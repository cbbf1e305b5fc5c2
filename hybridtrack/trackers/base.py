"""The one interface every tracker (and the observer) implements, and the checks of a direct call.

A tracker turns an ``Observation`` (time-stamped sensor data) into a ``SteeringCommand`` (a
road-wheel angle, or "no command" with the reason). Its state (filters, previous steering) is
explicit and ``reset`` puts it back, optionally at a given steering angle for a bumpless
handover. The algorithms also take a path and a pose directly (``steer``); ``check_call``
validates such a call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np

from hybridtrack.errors import HybridtrackError, ObservationError
from hybridtrack.trackers.geometry import check_path

if TYPE_CHECKING:
    from hybridtrack.maps.hdmap import HDMap
    from hybridtrack.sensors.imu import ImuSample
    from hybridtrack.sensors.nmea import GnssFix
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


def check_call(path, pose, speed, dt) -> tuple[np.ndarray, float, float, float, float, float | None]:
    """The arguments of ``steer(path, pose, speed, dt)`` checked: (path, x, y, yaw, speed, dt), or
    PathError / ObservationError naming what is wrong."""
    path = check_path(path)
    try:
        x, y, yaw = (float(v) for v in pose)
    except (TypeError, ValueError) as exc:
        raise ObservationError(f"pose must be (x, y, yaw), got {pose!r}") from exc
    speed = float(speed)
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
        raise ObservationError(f"pose is not finite: {(x, y, yaw)}")
    if not math.isfinite(speed):
        raise ObservationError(f"speed is not finite: {speed}")
    if dt is not None:
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ObservationError(f"dt must be a positive time in seconds, got {dt}")
    return path, x, y, yaw, speed, dt


def nearest_index(path: np.ndarray, x: float, y: float) -> int:
    """The index of the path point nearest to (x, y), where a path is read from (windowing)."""
    return int(np.argmin((path[:, 0] - x) ** 2 + (path[:, 1] - y) ** 2))


def require_map(hdmap: HDMap | None, tracker: str) -> HDMap:
    """A GPS tracker's map, or a typed error (its factory got None or something else)."""
    if hdmap is None or not hasattr(hdmap, "waypoints"):
        raise HybridtrackError(f"{tracker} needs an HDMap (hybridtrack.maps.HDMap), got {type(hdmap).__name__}; "
                               f"without a map, use the path-agnostic algorithm's steer(path, pose, speed)")
    return hdmap

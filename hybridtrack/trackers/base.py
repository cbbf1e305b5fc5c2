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

from hybridtrack.errors import HybridtrackError, ObservationError, PathError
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
    steer_angle: float | None = None  # [rad] measured road-wheel angle (steering-angle sensor on the vehicle bus)


class SteeringCommand(NamedTuple):  # a tuple: made every cycle, several times faster than a frozen dataclass
    steer: float | None  # [rad] road-wheel angle, None = no command this cycle
    source: str = ""  # the tracker that produced it (the observer names the one it chose)
    reason: str = ""  # why there is no command, or why this tracker was chosen
    stop: bool = False  # a minimal-risk stop: steer with this, and bring the car to a standstill
    speed: float | None = None  # [m/s] a speed cap the tracker asks for (None: the road's profile)

    @property
    def ok(self) -> bool:
        return self.steer is not None


class Tracker(Protocol):
    name: str
    rate_hz: float  # [Hz] its control rate
    needs: frozenset[str]  # sensors it reads: "gnss", "imu", "camera", "truth"

    def reset(self, steer: float = 0.0) -> None: ...

    def command(self, obs: Observation) -> SteeringCommand: ...


MAX_SPEED = 100.0  # [m/s] beyond any road vehicle: a larger speed is a unit or sensor error


def check_call(path, pose, speed, dt) -> tuple[np.ndarray, float, float, float, float, float | None]:
    """The arguments of ``steer(path, pose, speed, dt)`` checked: (path, x, y, yaw, speed, dt), or
    PathError / ObservationError naming what is wrong."""
    path = check_path(path)
    try:
        x, y, yaw = (float(v) for v in pose)
    except (TypeError, ValueError) as exc:
        raise ObservationError(f"pose must be (x, y, yaw), got {pose!r}") from exc
    try:
        speed = float(speed)
        dt = None if dt is None else float(dt)
    except (TypeError, ValueError) as exc:
        raise ObservationError(f"speed and dt must be numbers, got {speed!r} and {dt!r}") from exc
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
        raise ObservationError(f"pose is not finite: {(x, y, yaw)}")
    if not (math.isfinite(speed) and abs(speed) <= MAX_SPEED):
        raise ObservationError(f"speed must be finite and within +-{MAX_SPEED:.0f} m/s, got {speed}")
    if dt is not None and not (math.isfinite(dt) and dt > 0.0):
        raise ObservationError(f"dt must be a positive time in seconds, got {dt}")
    return path, x, y, yaw, speed, dt


def nearest_index(path: np.ndarray, x: float, y: float, yaw: float) -> int:
    """The index of the path point nearest to (x, y), where a path is read from (windowing); a
    PathError if the path ends there behind the rear axle (nothing ahead to track)."""
    i = int(np.argmin((path[:, 0] - x) ** 2 + (path[:, 1] - y) ** 2))
    if i == len(path) - 1 and (path[i, 0] - x) * math.cos(yaw) + (path[i, 1] - y) * math.sin(yaw) <= 0.0:
        raise PathError("the path ends behind the rear axle: nothing ahead to track")
    return i


def require_map(hdmap: HDMap | None, tracker: str) -> HDMap:
    """A GPS tracker's map, or a typed error (its factory got None or something else)."""
    if hdmap is None or not hasattr(hdmap, "waypoints"):
        raise HybridtrackError(f"{tracker} needs an HDMap (hybridtrack.maps.HDMap), got {type(hdmap).__name__}; "
                               f"without a map, use the path-agnostic algorithm's steer(path, pose, speed)")
    return hdmap

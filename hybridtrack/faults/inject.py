"""What each fault does to the measurements: the simulator asks a ``FaultInjector`` at every
sensor sample (docs/faults.md). Each event draws from its own random stream (model.fault_rng)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hybridtrack.faults.model import Fault, fault_rng

FLOAT_SIGMA = 0.25  # [m] per axis: a receiver flapping to RTK float has float's error (sensors/gnss.py)


@dataclass(frozen=True)
class GnssTamper:
    """What the active GNSS faults do to one epoch: added position error, the quality reported
    instead of RTK fixed, a HDOP floor, a frozen output."""

    offset: tuple[float, float] = (0.0, 0.0)  # [m] east, north
    float_quality: bool = False  # RTK fixed reported as RTK float (5)
    hdop: float | None = None
    freeze: bool = False


class _Event:
    """An event with its stream and what is drawn once for it (a direction, a side, a toggle plan)."""

    def __init__(self, fault: Fault, rng: np.random.Generator):
        self.fault, self.rng = fault, rng
        self.direction = float(rng.uniform(-math.pi, math.pi))  # multipath
        self.side = 1.0 if rng.random() < 0.5 else -1.0  # wrong lane
        self.centre = (float(rng.uniform(0.15, 0.85)), float(rng.uniform(0.35, 0.9)))  # glare (u, v share)
        toggles, t = [], fault.start
        if fault.kind == "rtk_flap":  # fixed -> float -> fixed ... each state about `magnitude` seconds
            while t < fault.end:
                t += float(rng.exponential(max(fault.magnitude, 0.05)))
                toggles.append(t)
        self.toggles = toggles


class FaultInjector:
    """The events of one run, asked by the simulator at each sample. ``faults``: the run's events
    (a scenario's own and a drawn schedule's), ``seed`` and ``scenario``: where their streams come
    from. Every method is the identity outside the events' windows (but for the bias an imu_drift built up)."""

    def __init__(self, faults, seed: int, scenario: str):
        self.events = [_Event(f, fault_rng(seed, scenario, i)) for i, f in enumerate(faults)]
        self._by_kind: dict[str, list[_Event]] = {}
        for e in self.events:
            self._by_kind.setdefault(e.fault.kind, []).append(e)
        self._last_wheel = 0.0

    def _active(self, kind: str, t: float) -> list[_Event]:
        return [e for e in self._by_kind.get(kind, ()) if e.fault.active(t)]

    # --- GNSS ------------------------------------------------------------------------------
    def gnss_outage(self, t: float) -> bool:
        return bool(self._active("gnss_outage", t))

    def gnss(self, t: float) -> GnssTamper | None:
        """The epoch at ``t``: None when no GNSS fault is active."""
        dx = dy = 0.0
        flt, hdop, freeze, any_ = False, None, False, False
        for e in self._active("multipath", t):
            dx += e.fault.magnitude * math.cos(e.direction)
            dy += e.fault.magnitude * math.sin(e.direction)
            any_ = True
        for e in self._active("rtk_flap", t):
            if sum(1 for x in e.toggles if x <= t) % 2 == 0:  # the first state is float
                flt = any_ = True
                dx += float(e.rng.normal(0.0, FLOAT_SIGMA))
                dy += float(e.rng.normal(0.0, FLOAT_SIGMA))
        for e in self._active("hdop_spike", t):
            hdop, any_ = max(hdop or 0.0, e.fault.magnitude), True
        if self._active("frozen_fix", t):
            freeze = any_ = True
        return GnssTamper((dx, dy), flt, hdop, freeze) if any_ else None

    def nmea(self, t: float, lines: list[str]) -> tuple[list[str], float]:
        """The sentences as they arrive (damaged or truncated in a burst), and their extra delay [s]."""
        delay = max((e.fault.magnitude for e in self._active("nmea_delay", t)), default=0.0)
        for e in self._active("nmea_corrupt", t):
            out = []
            for line in lines:
                if e.rng.random() < e.fault.magnitude:
                    k = int(e.rng.integers(1, len(line)))
                    if e.rng.random() < 0.5:
                        line = line[:k]  # truncated: the checksum is gone
                    else:
                        line = line[:k] + ("#" if line[k] != "#" else "%") + line[k + 1:]
                out.append(line)
            lines = out
        return lines, delay

    # --- camera and lane pipeline ----------------------------------------------------------------
    def camera_dropped(self, t: float) -> bool:
        return bool(self._active("camera_dropout", t))

    def camera_delay(self, t: float) -> float:
        return max((e.fault.magnitude for e in self._active("frame_delay", t)), default=0.0)

    def frame(self, t: float, frame):
        """A LaneFrame with occlusion, glare and false blobs painted in (a copy; labels or RGB)."""
        occl, glare, blobs = (self._active(k, t) for k in ("occlusion", "glare", "false_blobs"))
        if not (occl or glare or blobs) or frame.dropped:
            return frame
        rgb = frame.labels is None
        img = (frame.image if rgb else frame.labels).copy()
        h, w = img.shape[:2]
        for e in occl:  # a vehicle ahead: the lower middle of the image
            half = 0.5 * e.fault.magnitude * w
            img[int(0.4 * h):, max(int(w / 2 - half), 0):int(w / 2 + half)] = 90 if rgb else 0
        for e in glare:  # the sun: a washed-out disc
            cu, cv = e.centre[0] * w, e.centre[1] * h
            r = e.fault.magnitude * w
            vv, uu = np.ogrid[:h, :w]
            img[(uu - cu) ** 2 + (vv - cv) ** 2 <= r * r] = 255 if rgb else 0
        for e in blobs:  # spurious blobs of a lane label, new ones every frame
            for _ in range(int(round(e.fault.magnitude))):
                u0, v0 = int(e.rng.integers(0, w)), int(e.rng.integers(int(0.4 * h), h))
                a, b = int(e.rng.integers(8, 60)), int(e.rng.integers(4, 20))
                img[max(v0 - b, 0):v0 + b, max(u0 - a, 0):u0 + a] = 255 if rgb else int(e.rng.integers(1, 5))
        return replace(frame, image=img) if rgb else replace(frame, labels=img)

    def lanes(self, t: float, result):
        """The lane pipeline's LaneResult, locked onto the neighbouring lane during a wrong_lane event:
        the path shifted one lane width, and equation 7 judged on the shifted offset, as the pipeline would."""
        events = self._active("wrong_lane", t)
        if not events or result is None or result.path is None:
            return result
        shift = sum(e.side * e.fault.magnitude for e in events) * result.lane_width
        path = result.path.copy()
        path[:, 1] += shift
        offset = None if result.offset_at_vehicle is None else result.offset_at_vehicle + shift
        reliable = int(offset is not None and abs(offset) < 0.2 * result.lane_width)
        return replace(result, path=path, offset_at_vehicle=offset, lane_reliability=reliable)

    # --- IMU, wheel speed, actuator -------------------------------------------------------------
    def imu(self, t: float, sample):
        bias = rate = 0.0
        for e in self._active("imu_bias_step", t):
            bias += math.radians(e.fault.magnitude)
        for e in self._by_kind.get("imu_drift", ()):  # the bias built up stays: an integrated yaw does not drift back
            if t >= e.fault.start:
                bias += math.radians(e.fault.magnitude) * (min(t, e.fault.end) - e.fault.start)
                if t < e.fault.end:
                    rate += math.radians(e.fault.magnitude)  # the gyro's bias shows in the yaw rate too
        if bias == 0.0 and rate == 0.0:
            return sample
        yaw = math.atan2(math.sin(sample.yaw + bias), math.cos(sample.yaw + bias))
        return replace(sample, yaw=yaw, yaw_rate=sample.yaw_rate + rate)

    def wheel(self, t: float, value: float) -> float:
        if self._active("wheel_dropout", t):
            return self._last_wheel  # the last value received, held
        for e in self._active("wheel_noise", t):
            value = max(value + float(e.rng.normal(0.0, e.fault.magnitude)), 0.0)
        self._last_wheel = value
        return value

    def actuator(self, t: float) -> tuple[float, float]:
        """(extra dead time [s], rate-limit factor) of the steering now."""
        delay = max((e.fault.magnitude for e in self._active("actuator_delay", t)), default=0.0)
        rate = min((e.fault.magnitude for e in self._active("actuator_rate", t)), default=1.0)
        return delay, rate

    def max_actuator_delay(self) -> float:
        return max((e.fault.magnitude for e in self._by_kind.get("actuator_delay", ())), default=0.0)

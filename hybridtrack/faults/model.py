"""The fault model: seeded, time-windowed fault events on every sensor and the steering actuator.

A ``Fault`` is one event: its ``kind``, when it starts and how long it lasts [s, simulation time],
and one ``magnitude`` in the kind's unit (``KINDS``). A ``FaultSchedule`` is the list of events of
one run, drawn by :func:`draw_schedule` from a seed and an intensity, or written into a scenario
file under its ``faults:`` key (:func:`parse_faults`). What each kind does to the measurements is
``inject.py``; the magnitudes and their sources are in ``docs/faults.md``.

Random streams: each event has its own generator, derived from the run's noise seed, the scenario's
name and the event's index (:func:`fault_rng`), so no stream is shared between scenes, events or
seeds, and adding an event does not change the others.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import asdict, dataclass

import numpy as np

from hybridtrack.errors import HybridtrackError


class FaultError(HybridtrackError):
    """A fault that cannot be: an unknown kind, a window or magnitude out of range."""


@dataclass(frozen=True)
class FaultKind:
    group: str  # gnss, camera, imu, wheel, actuator
    duration: tuple[float, float]  # [s] the window, as drawn at full intensity
    magnitude: tuple[float, float]  # in ``unit``, as drawn at full intensity
    unit: str
    what: str


KINDS: dict[str, FaultKind] = {
    # GNSS: the receiver's output (the NMEA text it writes)
    "gnss_outage": FaultKind("gnss", (1.0, 60.0), (0.0, 0.0), "-",
                             "no position (GGA quality 0); afterwards RTK float until RTK fixed returns after 10-60 s"),
    "rtk_flap": FaultKind("gnss", (5.0, 40.0), (0.5, 5.0), "s",
                          "RTK fixed and float alternate, each state lasting about `magnitude` seconds"),
    "hdop_spike": FaultKind("gnss", (1.0, 20.0), (3.0, 15.0), "-", "HDOP rises to `magnitude` (quality kept)"),
    "multipath": FaultKind("gnss", (0.2, 3.0), (1.0, 10.0), "m",
                           "the position jumps `magnitude` m in a random direction; quality stays 4, HDOP nominal"),
    "frozen_fix": FaultKind("gnss", (1.0, 10.0), (0.0, 0.0), "-",
                            "the receiver repeats its last position with fresh times; quality stays as it was"),
    "nmea_delay": FaultKind("gnss", (1.0, 20.0), (0.1, 2.0), "s", "sentences arrive `magnitude` seconds late (stale)"),
    "nmea_corrupt": FaultKind("gnss", (0.5, 10.0), (0.3, 1.0), "-",
                              "each sentence is damaged or truncated with probability `magnitude`"),
    # camera and the lane pipeline
    "camera_dropout": FaultKind("camera", (0.1, 3.0), (0.0, 0.0), "-", "no frame arrives"),
    "occlusion": FaultKind("camera", (0.5, 10.0), (0.3, 0.8), "-",
                           "a vehicle ahead hides the lower-middle `magnitude` of the image width"),
    "glare": FaultKind("camera", (0.5, 8.0), (0.2, 0.6), "-",
                       "a washed-out disc of radius `magnitude` x image width: no lane pixels inside"),
    "false_blobs": FaultKind("camera", (0.5, 10.0), (1.0, 6.0), "-",
                             "`magnitude` spurious blobs of lane label in every frame"),
    "frame_delay": FaultKind("camera", (0.5, 10.0), (0.05, 0.3), "s",
                             "each lane measurement arrives `magnitude` seconds later"),
    "wrong_lane": FaultKind("camera", (0.5, 8.0), (1.0, 1.0), "lane",
                            "the lane pipeline returns the neighbouring lane's path (shifted one lane width)"),
    # IMU
    "imu_bias_step": FaultKind("imu", (5.0, 60.0), (0.5, 5.0), "deg", "the yaw jumps by `magnitude` degrees"),
    "imu_drift": FaultKind("imu", (5.0, 60.0), (0.05, 0.5), "deg/s",
                           "the yaw drifts at `magnitude` deg/s; the bias built up stays after the window"),
    # wheel speed
    "wheel_noise": FaultKind("wheel", (2.0, 30.0), (0.2, 1.0), "m/s", "extra white noise of `magnitude` m/s (sigma)"),
    "wheel_dropout": FaultKind("wheel", (0.1, 2.0), (0.0, 0.0), "-",
                               "the wheel-speed signal is lost: the last value is held"),
    # steering actuator
    "actuator_delay": FaultKind("actuator", (2.0, 30.0), (0.05, 0.3), "s",
                                "the steering's dead time grows by `magnitude` seconds"),
    "actuator_rate": FaultKind("actuator", (2.0, 30.0), (0.3, 0.7), "-",
                               "the steering rate limit falls to `magnitude` of its value"),
}
GROUPS = tuple(dict.fromkeys(k.group for k in KINDS.values()))
SIGNED = ("imu_bias_step", "imu_drift")  # drawn with a random sign: the yaw goes off either way

# low / mid / high: events per minute of driving, and the share of each range drawn from (from its low end)
INTENSITIES: dict[str, tuple[float, float]] = {"low": (1.0, 1.0 / 3.0), "mid": (2.0, 2.0 / 3.0), "high": (4.0, 1.0)}
FIRST_AT = 5.0  # [s] no event before the car has settled
MAX_DURATION = 600.0  # [s] a run's time limit
MAX_START = 1e6  # [s] 11.6 days: later than any run, and where the time still resolves a 0.05 s RTK flap


@dataclass(frozen=True)
class Fault:
    """One event: ``kind`` (a key of KINDS) from ``start`` for ``duration`` seconds, of ``magnitude``."""

    kind: str
    start: float  # [s] simulation time
    duration: float  # [s]
    magnitude: float = 0.0  # in KINDS[kind].unit

    def __post_init__(self):
        if not isinstance(self.kind, str) or self.kind not in KINDS:
            raise FaultError(f"unknown fault kind {self.kind!r}; valid kinds: {', '.join(KINDS)}")
        for name in ("start", "duration", "magnitude"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise FaultError(f"fault {self.kind}: {name} must be a finite number, got {v!r}")
        if not 0.0 <= self.start <= MAX_START:
            raise FaultError(f"fault {self.kind}: start must be >= 0 s and at most {MAX_START:g} s, got {self.start}")
        if not 0.0 < self.duration <= MAX_DURATION:
            raise FaultError(f"fault {self.kind}: duration must be in (0, {MAX_DURATION:g}] s, got {self.duration}")
        lo, hi = _allowed(self.kind)
        if not lo <= self.magnitude <= hi:
            k = KINDS[self.kind]
            raise FaultError(f"fault {self.kind}: magnitude must be in [{lo:g}, {hi:g}] {k.unit}, got {self.magnitude}")

    @property
    def end(self) -> float:
        return self.start + self.duration

    @property
    def group(self) -> str:
        return KINDS[self.kind].group

    def active(self, t: float) -> bool:
        return self.start <= t < self.end

    def as_dict(self) -> dict:
        return asdict(self)


def _allowed(kind: str) -> tuple[float, float]:
    """The magnitudes a hand-written fault of ``kind`` may have: shares stay in [0, 1], a wrong
    lane is -2 to 2 lanes (its sign the side), the rest from 0 to five times the drawn range."""
    if kind in ("nmea_corrupt", "actuator_rate", "occlusion", "glare"):
        return 0.0, 1.0
    if kind == "wrong_lane":
        return -2.0, 2.0
    hi = 5.0 * KINDS[kind].magnitude[1]
    return (-hi if kind in SIGNED else 0.0), hi


@dataclass(frozen=True)
class FaultSchedule:
    """The fault events of one run (sorted by start) and where they came from."""

    faults: tuple[Fault, ...] = ()
    seed: int | None = None  # the schedule's seed when drawn (replay: the same seed, scenario and intensity)
    intensity: str | None = None

    def __len__(self) -> int:
        return len(self.faults)

    def kinds(self) -> list[str]:
        return sorted({f.kind for f in self.faults})

    def as_dict(self) -> dict:
        return {"seed": self.seed, "intensity": self.intensity, "faults": [f.as_dict() for f in self.faults]}


def scene_key(name: str) -> int:
    """A stable 32-bit number for a scenario's name (the same on every machine and Python)."""
    return zlib.crc32(name.encode("utf-8"))


def fault_rng(seed: int, scenario: str, index: int) -> np.random.Generator:
    """The random stream of event ``index`` of a run with noise seed ``seed`` on ``scenario``."""
    return np.random.default_rng(np.random.SeedSequence([seed, scene_key(scenario), 0xFA17, index]))


def draw_schedule(seed: int, scenario: str, drive_time: float, intensity: str = "mid",
                  kinds: list[str] | None = None) -> FaultSchedule:
    """A random schedule for one run: Poisson many events (the intensity's rate per minute over
    ``drive_time`` seconds, at least one), each of a kind drawn uniformly from ``kinds`` (all by
    default), starting uniformly after FIRST_AT, with duration and magnitude uniform in the
    intensity's share of the kind's ranges. Deterministic in (seed, scenario, intensity, kinds);
    the k-th event of a schedule is the same at every intensity but for its scaled duration and
    magnitude (paired comparisons).

    >>> s = draw_schedule(3, "shuttle", 240.0, "mid")
    >>> s == draw_schedule(3, "shuttle", 240.0, "mid"), len(s) >= 1
    (True, True)
    """
    if intensity not in INTENSITIES:
        raise FaultError(f"unknown intensity {intensity!r}; valid: {', '.join(INTENSITIES)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise FaultError(f"a schedule's seed must be a non-negative integer, got {seed!r}")
    if not math.isfinite(drive_time) or drive_time <= FIRST_AT:
        raise FaultError(f"drive time must be finite and above {FIRST_AT:g} s, got {drive_time}")
    pool = list(kinds or KINDS)
    for k in pool:
        if k not in KINDS:
            raise FaultError(f"unknown fault kind {k!r}; valid kinds: {', '.join(KINDS)}")
    rate, share = INTENSITIES[intensity]
    streams = np.random.SeedSequence([seed, scene_key(scenario), 0x5CED]).spawn(2)
    count, rng = (np.random.default_rng(s) for s in streams)  # the count apart: the events pair across intensities
    n = max(1, int(count.poisson(rate * drive_time / 60.0)))
    faults = []
    for _ in range(n):
        kind = pool[int(rng.integers(len(pool)))]
        k = KINDS[kind]
        d_lo, d_hi = k.duration
        m_lo, m_hi = k.magnitude
        duration = float(rng.uniform(d_lo, d_lo + share * (d_hi - d_lo)))
        magnitude = float(rng.uniform(m_lo, m_lo + share * (m_hi - m_lo)))
        if kind in SIGNED:
            magnitude = -magnitude if rng.random() < 0.5 else magnitude
        start = float(rng.uniform(FIRST_AT, drive_time))
        faults.append(Fault(kind, round(start, 2), round(duration, 2), round(magnitude, 3)))
    faults.sort(key=lambda f: (f.start, f.kind))
    return FaultSchedule(tuple(faults), seed, intensity)


def parse_faults(items, fail) -> tuple[Fault, ...]:
    """A scenario file's ``faults:`` list: mappings with ``kind``, ``at`` [s], ``for`` [s] and, where
    the kind has one, ``magnitude``. ``fail(key, problem)`` raises the loader's error."""
    if items is None:
        return ()
    if not isinstance(items, list):
        fail("faults", f"must be a list, got {type(items).__name__}")
    out = []
    for i, item in enumerate(items):
        key = f"faults[{i}]"
        if not isinstance(item, dict):
            fail(key, f"must be a mapping, got {type(item).__name__}")
        unknown = set(item) - {"kind", "at", "for", "magnitude"}
        if unknown:
            fail(f"{key}.{sorted(unknown, key=str)[0]}", "unknown key (valid keys: at, for, kind, magnitude)")
        for name in ("kind", "at", "for"):
            if name not in item:
                fail(f"{key}.{name}", "missing required key")
        if not isinstance(item["kind"], str):
            fail(f"{key}.kind", f"must be a fault kind (a string), got {item['kind']!r}")
        try:
            out.append(Fault(item["kind"], item["at"], item["for"], item.get("magnitude", _default(item["kind"]))))
        except FaultError as exc:
            fail(key, str(exc))
    return tuple(sorted(out, key=lambda f: (f.start, f.kind)))


def _default(kind) -> float:
    """A hand-written fault without a magnitude: the middle of its range."""
    if kind not in KINDS:
        return 0.0  # Fault() names the unknown kind
    lo, hi = KINDS[kind].magnitude
    return 0.5 * (lo + hi)

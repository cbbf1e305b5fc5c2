"""Random roads in the scenario format (``hybridtrack roads generate``, docs/scenarios.md).

A road is a chain of elements drawn from a profile (``profiles.py``): curves as
clothoid-arc-clothoid, S-bends (a curve reversing straight into an opposite one), hairpins,
roundabouts and intersections, with straights between them. Over the chain the generator lays
lanes, a speed profile from the road's lateral-acceleration budget (the slow-down starts before
each curve), tunnels and other degraded-GNSS zones (on straights and curves alike; RTK
reacquires after them as the simulated receiver does), junction mouths with a line missing, worn
or absent paint, and banking.

Road ``k`` of ``--seed S`` is drawn from its own generator, seeded with (S + k, profile), so a road
is identified by its profile and seed (``mixed-01042``) and the same seed gives the same file.
A road is kept only if the ``reference`` driver succeeds on it (noise seed 0).
"""

from __future__ import annotations

import math
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from hybridtrack.errors import HybridtrackError, check_count
from hybridtrack.roads.profiles import ELEMENTS, RoadProfile, get_profile

GENERATOR_VERSION = 1
FINAL_STRAIGHT = (60.0, 90.0)  # [m] the last straight, run-out (30 m) included
FIRST_STRAIGHT = (40.0, 80.0)  # [m] settling before the first element
MIN_KMH = 10.0
MAX_ARC = 300.0  # [m] longest curve
SPEED_LEAD_S = 1.5  # [s] a curve's limit starts this long (at the road's cap) before it: the speed
# controller closes its error with a 1.5 s time constant and brakes ahead of the limit on its own
_PROFILE_CODE = {"mixed": 0, "urban": 1, "rural": 2}


class RoadGenerationError(HybridtrackError):
    """A road could not be generated or is not drivable (with --strict)."""


def road_name(profile: str, seed: int) -> str:
    return f"{profile}-{seed:05d}"


def _r(x: float) -> float:
    return round(float(x), 3)


@dataclass
class _Builder:
    rng: np.random.Generator
    prof: RoadProfile
    segments: list[dict] = field(default_factory=list)
    s: float = 0.0
    pieces: list[tuple[str, float, float, float]] = field(default_factory=list)  # kind, from, to, radius
    zones: dict[str, list[dict]] = field(default_factory=lambda: {
        k: [] for k in ("layout", "markings", "tags", "corridor", "gnss", "bank")})
    limits: list[tuple[float, float, float]] = field(default_factory=list)  # from, to, km/h
    features: dict[str, int] = field(default_factory=dict)
    cap: float = 50.0  # [km/h] the road's speed cap
    a_lat: float = 2.0  # [m/s^2] the road's lateral-acceleration budget

    def u(self, lo_hi: tuple[float, float]) -> float:
        return float(self.rng.uniform(*lo_hi))

    def log_u(self, lo_hi: tuple[float, float]) -> float:
        return float(math.exp(self.rng.uniform(math.log(lo_hi[0]), math.log(lo_hi[1]))))

    def count(self, name: str) -> None:
        self.features[name] = self.features.get(name, 0) + 1

    # --- segments ---
    def straight(self, length: float) -> None:
        length = _r(length)
        self.segments.append({"type": "straight", "length": length})
        self.pieces.append(("straight", self.s, self.s + length, math.inf))
        self.s += length

    def clothoid(self, length: float, k0: float, k1: float) -> None:
        length = _r(length)
        self.segments.append({"type": "clothoid", "length": length, "curvature_start": round(k0, 6),
                              "curvature_end": round(k1, 6)})
        self.s += length

    def arc(self, radius: float, angle_deg: float, turn: int) -> None:
        radius, angle_deg = _r(radius), round(angle_deg, 4)
        self.segments.append({"type": "arc", "radius": radius, "angle_deg": angle_deg,
                              "turn": "left" if turn > 0 else "right"})
        self.s += radius * math.radians(angle_deg)

    # --- elements ---
    def _transition(self, radius: float, turn_rad: float) -> float:
        """Clothoid length for a curve: parameter A = sqrt(R L) in [R/3, R] (road design practice),
        at least 3 m, at most 150 m, and together less than 80 % of the turn."""
        a = radius * self.rng.uniform(1.0 / 3.0, 1.0)
        length = min(max(a * a / radius, 3.0), 150.0)
        return min(length, 0.4 * turn_rad * radius)

    def curve(self, radius: float, angle_deg: float, turn: int, kind: str = "curve") -> None:
        s0 = self.s
        k = turn / radius
        lc = self._transition(radius, math.radians(angle_deg))
        arc_deg = angle_deg - math.degrees(lc / radius)  # two clothoids turn lc / (2R) each
        self.clothoid(lc, 0.0, k)
        self.arc(radius, arc_deg, turn)
        self.clothoid(lc, k, 0.0)
        self._curve_zones(kind, s0, radius, turn)

    def _curve_zones(self, kind: str, s0: float, radius: float, turn: int) -> None:
        self.pieces.append((kind, s0, self.s, radius))
        self.limit(s0, self.s, radius)
        if self.prof.p_bank > 0 and self.rng.random() < self.prof.p_bank:
            deg = round(turn * self.u(self.prof.bank_deg), 2)  # raised on the outside of the turn
            self.zones["bank"].append({"from": _r(s0), "to": _r(self.s), "deg": deg})
            self.count("banked curve")

    def s_bend(self) -> None:
        r1, r2 = self.log_u(self.prof.radius), self.log_u(self.prof.radius)
        turn = 1 if self.rng.random() < 0.5 else -1
        a1 = min(self.u((20.0, 90.0)), math.degrees(MAX_ARC / r1))
        a2 = min(self.u((20.0, 90.0)), math.degrees(MAX_ARC / r2))
        s0 = self.s
        l1 = self._transition(r1, math.radians(a1))
        l2 = self._transition(r2, math.radians(a2))
        lrev = 0.5 * (l1 + l2)
        k1, k2 = turn / r1, -turn / r2
        self.clothoid(l1, 0.0, k1)
        self.arc(r1, a1, turn)
        self.clothoid(lrev, k1, k2)  # the reversal: curvature straight through zero
        self.arc(r2, a2, -turn)
        self.clothoid(l2, k2, 0.0)
        self.pieces.append(("s_bend", s0, self.s, min(r1, r2)))
        self.limit(s0, self.s, min(r1, r2))

    def hairpin(self) -> None:
        radius = self.u(self.prof.hairpin_radius)
        self.curve(radius, self.u((150.0, 180.0)), 1 if self.rng.random() < 0.5 else -1, "hairpin")

    def roundabout(self) -> None:
        """Right entry curve, the ring counter-clockwise, right exit curve: one wide lane, faint or
        no paint on the ring, none at the mouths; tagged roundabout (complex for the map)."""
        r_ring, r_mouth = self.u((12.0, 22.0)), self.u((15.0, 25.0))
        mouth_deg, ring_deg = self.u((30.0, 50.0)), self.u((90.0, 270.0))
        s0 = self.s
        self.arc(r_mouth, mouth_deg, -1)
        s_ring = self.s
        self.arc(r_ring, ring_deg, 1)
        s_exit = self.s
        self.arc(r_mouth, mouth_deg, -1)
        a, b = _r(s0), _r(self.s)
        self.zones["layout"].append({"from": a, "to": b, "width": round(self.u((4.5, 5.5)), 2),
                                     "same_direction": 1, "opposing": 0, "ego": 1})
        self.zones["tags"].append({"from": a, "to": b, "tag": "roundabout"})
        self.zones["markings"] += [
            {"from": a, "to": _r(s_ring), "which": "all", "type": "none"},
            {"from": _r(s_ring), "to": _r(s_exit), "which": "all",
             "type": "faint" if self.rng.random() < 0.6 else "none"},
            {"from": _r(s_exit), "to": b, "which": "all", "type": "none"},
        ]
        self.pieces.append(("roundabout", s0, self.s, min(r_ring, r_mouth)))
        self.limit(s0, self.s, min(r_ring, r_mouth), cap=25.0)

    def intersection(self, lanes: dict) -> None:
        """A 90 degree turn of radius 12-25 m across a box without markings; the corridor is the
        box's drivable area (SPEC section 8)."""
        radius = self.u((12.0, 25.0))
        turn = 1 if self.rng.random() < 0.55 else -1
        s0 = self.s
        self.straight(6.0)
        self.arc(radius, 90.0, turn)
        self.straight(6.0)
        a, b = _r(s0), _r(self.s)
        w, same, ego = lanes["width"], lanes["same_direction"], lanes["ego"]
        left = w / 2 + (same - ego) * w + self.u((0.8, 1.5))
        right = w / 2 + (ego - 1) * w + self.u((1.5, 2.5))
        self.zones["tags"].append({"from": a, "to": b, "tag": "intersection"})
        self.zones["markings"].append({"from": a, "to": b, "which": "all", "type": "none"})
        self.zones["corridor"].append({"from": a, "to": b, "left": round(left, 2), "right": round(right, 2)})
        self.pieces.append(("intersection", s0, self.s, radius))
        self.limit(s0, self.s, radius, cap=25.0)

    def limit(self, s0: float, s1: float, radius: float, cap: float | None = None) -> None:
        """The speed limit over a curve from the lateral-acceleration budget (v^2 / R <= a_lat)."""
        kmh = max(min(3.6 * math.sqrt(self.a_lat * radius), self.cap, cap or math.inf), MIN_KMH)
        lead = SPEED_LEAD_S * self.cap / 3.6 + 5.0
        self.limits.append((max(s0 - lead, 0.0), s1, math.floor(kmh)))


def generate_road(seed: int, profile: str | RoadProfile = "mixed") -> dict:
    """The scenario data (the YAML mapping) of one random road."""
    prof = get_profile(profile) if isinstance(profile, str) else profile
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise RoadGenerationError(f"road seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng([int(seed), _PROFILE_CODE.get(prof.name, 99), GENERATOR_VERSION])
    b = _Builder(rng, prof)
    b.cap = float(math.floor(b.u(prof.speed_cap)))
    b.a_lat = round(b.u(prof.a_lat), 2)
    same = int(rng.choice([1, 2, 3], p=np.array(prof.same_direction) / sum(prof.same_direction)))
    opposing = int(rng.choice([0, 1, 2], p=np.array(prof.opposing) / sum(prof.opposing)))
    lanes = {"width": round(b.u(prof.lane_width), 2), "same_direction": same, "opposing": opposing,
             "ego": int(rng.integers(1, same + 1))}

    # --- the chain of elements ---
    b.straight(b.u(FIRST_STRAIGHT))
    target = b.u(prof.length)
    kinds = list(ELEMENTS)
    weights = np.array([prof.elements.get(k, 0.0) for k in kinds])
    while b.s < target:
        kind = kinds[int(rng.choice(len(kinds), p=weights / weights.sum()))]
        b.count(kind.replace("_", "-"))
        if kind == "curve":
            radius = b.log_u(prof.radius)  # a wide curve turns less: its arc is at most MAX_ARC long
            b.curve(radius, min(b.u(prof.angle), math.degrees(MAX_ARC / radius)), 1 if rng.random() < 0.5 else -1)
        elif kind == "s_bend":
            b.s_bend()
        elif kind == "hairpin":
            b.hairpin()
        elif kind == "roundabout":
            b.straight(b.u((15.0, 30.0)))  # the approach
            b.roundabout()
        else:
            b.straight(b.u((10.0, 30.0)))
            b.intersection(lanes)
        if rng.random() < prof.p_straight:
            b.straight(b.u(prof.straight))
    b.straight(b.u(FINAL_STRAIGHT))
    length = b.s

    _place_gnss_zones(b, length)
    _place_junctions(b, lanes)
    _place_worn_paint(b, length)
    speed = _speed_profile(b.limits, b.cap, length)
    name = road_name(prof.name, int(seed))
    summary = ", ".join(f"{v} {k}{'s' if v > 1 else ''}" for k, v in sorted(b.features.items()))
    data = {
        "name": name,
        "description": (f"random road (profile {prof.name}, road seed {seed}, generator v{GENERATOR_VERSION}): "
                        f"{length:.0f} m, cap {b.cap:.0f} km/h, lateral-acceleration budget {b.a_lat} m/s2; "
                        f"{summary or 'straight only'}"),
        "origin": {"lat": round(35.70 + rng.uniform(-0.05, 0.05), 6),
                   "lon": round(128.45 + rng.uniform(-0.05, 0.05), 6),
                   "heading_deg": round(float(rng.uniform(-180.0, 180.0)), 3), "utm_zone": 52},
        "lanes": lanes,
        "road": b.segments,
    }
    for key in ("layout", "markings", "tags", "corridor", "gnss", "bank"):
        if b.zones[key]:
            data[key] = sorted(b.zones[key], key=lambda z: z["from"])
    data["speed"] = speed
    data["start"] = {"s": 0.0, "lateral": round(float(rng.uniform(-0.3, 0.3)), 3),
                     "yaw_deg": round(float(rng.uniform(-2.0, 2.0)), 3)}
    return data


def _free(b: _Builder, a: float, z: float, key: str) -> bool:
    return all(z <= o["from"] or a >= o["to"] for o in b.zones[key])


def _place_gnss_zones(b: _Builder, length: float) -> None:
    """Tunnels (tagged; no RTK inside: a plain or differential fix, or none; the position drifts
    or freezes) and other degraded-GNSS stretches (hillside, urban canyon: float or plain fix),
    anywhere on the road: straights and curves alike."""
    km = length / 1000.0
    rng, prof = b.rng, b.prof
    for kind, rate, span in (("tunnel", prof.tunnels_per_km, prof.tunnel_length),
                             ("zone", prof.gnss_zones_per_km, prof.gnss_zone_length)):
        for _ in range(int(rng.poisson(rate * km))):
            zl = b.u(span)
            hi = length - 40.0 - zl
            if hi <= 40.0:
                continue
            a = b.u((40.0, hi))
            a, z = _r(a), _r(a + zl)
            if not _free(b, a, z, "gnss") or (kind == "tunnel" and _tagged(b, a - 20.0, z + 20.0, ("roundabout",
                                                                                                 "intersection"))):
                continue  # no roundabout or intersection inside a tunnel
            if kind == "tunnel":
                quality = int(rng.choice([1, 2, 0], p=[0.6, 0.2, 0.2]))
                zone = {"from": a, "to": z, "quality": quality, "hdop": round(b.u((3.5, 8.0)), 2),
                        "drift": round(b.u((0.1, 0.8)), 2), "freeze": bool(rng.random() < 0.15)}
                b.zones["tags"].append({"from": a, "to": z, "tag": "tunnel"})
                b.count("tunnel")
            else:
                quality = int(rng.choice([5, 1], p=[0.6, 0.4]))
                hdop = b.u((1.5, 4.0)) if quality == 5 else b.u((3.0, 6.0))
                zone = {"from": a, "to": z, "quality": quality, "hdop": round(hdop, 2),
                        "drift": round(b.u((0.05, 0.4)), 2), "freeze": False}
                b.count("degraded-GNSS zone")
            b.zones["gnss"].append(zone)


def _tagged(b: _Builder, a: float, z: float, tags: tuple[str, ...] = ("junction", "roundabout", "intersection")
            ) -> bool:
    return any(not (z <= t["from"] or a >= t["to"]) for t in b.zones["tags"] if t["tag"] in tags)


def _place_junctions(b: _Builder, lanes: dict) -> None:
    """Junction mouths (10-30 m) on straights: the curb line (a road joins from the right) or the
    centre line (from the left) is absent over the mouth; tagged junction."""
    rng = b.rng
    left_role = "center" if lanes["opposing"] > 0 else "curb_left"
    for kind, s0, s1, _ in list(b.pieces):
        if kind != "straight" or s1 - s0 < 40.0:
            continue
        for _ in range(int(rng.poisson(b.prof.junctions_per_km * (s1 - s0) / 1000.0))):
            zl = b.u((10.0, 30.0))
            if s1 - s0 - zl < 20.0:
                continue
            a = _r(b.u((s0 + 10.0, s1 - 10.0 - zl)))
            z = _r(a + zl)
            if _tagged(b, a - 5.0, z + 5.0):
                continue
            which = "curb_right" if rng.random() < 0.6 else left_role
            b.zones["tags"].append({"from": a, "to": z, "tag": "junction"})
            b.zones["markings"].append({"from": a, "to": z, "which": which, "type": "none"})
            b.count("junction mouth")


def _place_worn_paint(b: _Builder, length: float) -> None:
    """Faint (worn) or absent paint over a stretch, on both of the ego lane's lines or one."""
    rng = b.rng
    for _ in range(int(rng.poisson(b.prof.worn_per_km * length / 1000.0))):
        zl = b.u(b.prof.worn_length)
        hi = length - 40.0 - zl
        if hi <= 20.0:
            continue
        a = _r(b.u((20.0, hi)))
        z = _r(a + zl)
        if _tagged(b, a, z):
            continue
        kind = "faint" if rng.random() < 0.6 else "none"
        which = str(rng.choice(["all", "left", "right"], p=[0.4, 0.3, 0.3]))
        b.zones["markings"].append({"from": a, "to": z, "which": which, "type": kind})
        b.count("worn paint" if kind == "faint" else "missing paint")


def _speed_profile(limits: list[tuple[float, float, float]], cap: float, length: float) -> list[dict]:
    """Piecewise-constant limit: the road's cap, lowered over each curve (and its lead-in)."""
    grid = np.arange(0.0, length + 1.0, 1.0)
    v = np.full(len(grid), cap)
    for a, z, kmh in limits:
        m = (grid >= math.floor(a)) & (grid < math.ceil(z))
        v[m] = np.minimum(v[m], kmh)
    change = np.flatnonzero(np.diff(v)) + 1
    out = [{"from": 0, "kmh": float(v[0])}]
    out += [{"from": float(grid[i]), "kmh": float(v[i])} for i in change]
    return out


# --- files ---

@dataclass
class GeneratedRoads:
    written: list[Path]
    skipped: list[tuple[str, str]]  # (road name, why it is not drivable)


def check_drivable(path: str | Path) -> str | None:
    """None if the reference driver succeeds on the road (noise seed 0), else why not."""
    from hybridtrack.sim.simulator import simulate

    res = simulate(str(path), "reference", 0)
    return None if res.success else res.failure_reason


def check_generate(n: int, seed: int, profile: str, out: str | Path, workers: int | None = None,
                   executor: str = "local", address: str | None = None) -> RoadProfile:
    """The arguments of ``generate_roads``, checked before anything is drawn; returns the profile."""
    from hybridtrack.scale import check_executor

    check_count("--n", n, 1, RoadGenerationError)
    check_count("--seed", seed, 0, RoadGenerationError)
    if workers is not None:
        check_count("--workers", workers, 1, RoadGenerationError)
    check_executor(executor, address)
    if Path(out).exists() and not Path(out).is_dir():
        raise RoadGenerationError(f"--out {out} exists and is not a directory")
    return get_profile(profile)


def _check_task(task: tuple[str]) -> tuple[bool, object]:
    """(True, why or None), or (False, the exception the check raised): raised in seed order."""
    try:
        return True, check_drivable(*task)
    except Exception as exc:  # noqa: BLE001 - generate_roads raises it when its road's turn comes
        return False, exc


def generate_roads(n: int, seed: int, out: str | Path, profile: str = "mixed", strict: bool = False,
                   check: bool = True, progress: Callable[[int, int, str], None] | None = None,
                   workers: int | None = None, executor: str = "local", address: str | None = None) -> GeneratedRoads:
    """Write ``n`` drivable roads into ``out``: road seeds ``seed``, ``seed + 1``, ... A road the
    reference cannot drive is skipped (the next seed is drawn instead), or with ``strict`` refused.

    The reference drives (the drivability checks) run on ``executor`` (``workers`` processes, or a
    Ray cluster at ``address``), as many roads at a time as are still missing. The roads of a
    round are drawn into a hidden folder inside ``out`` and their outcomes taken in seed order:
    only the drivable roads up to the n-th are moved into ``out``, so the files, the skipped roads
    and the errors are those of checking one road after the other, and a run that stops (an error,
    Ctrl-C) leaves no road behind that was not found drivable."""
    from hybridtrack.scale import make_executor

    prof = check_generate(n, seed, profile, out, workers, executor, address)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    skipped: list[tuple[str, str]] = []
    k = seed
    with make_executor(executor, workers, address) as ex:
        while len(written) < n:
            drawing = Path(tempfile.mkdtemp(prefix=".drawing-", dir=out))
            try:
                batch = []  # (name, path in the hidden folder) of the roads drawn this round, in seed order
                for _ in range(n - len(written)):
                    data = generate_road(k, prof)
                    path = drawing / f"{data['name']}.yaml"
                    path.write_text(f"# hybridtrack roads generate --profile {prof.name}: road seed {k}\n"
                                    + yaml.safe_dump(data, sort_keys=False, width=120, default_flow_style=None),
                                    encoding="utf-8")
                    batch.append((data["name"], path))
                    k += 1
                verdicts = [(True, None)] * len(batch)
                if check:
                    done = 0

                    def tick(i: int, verdict, batch=batch) -> None:
                        nonlocal done
                        done += verdict == (True, None)
                        if progress:
                            progress(min(n, len(written) + done), n, batch[i][0])

                    verdicts = ex.map(_check_task, [(str(path),) for _, path in batch], tick)
                for (name, path), (ran, why) in zip(batch, verdicts, strict=True):
                    if len(written) == n or len(skipped) > 2 * n + 10:
                        break  # the rest of the round is not needed (or not reached)
                    if not ran:
                        raise why
                    if why is None:
                        written.append(path.replace(out / path.name))
                        continue
                    if strict:
                        raise RoadGenerationError(f"road {name} is not drivable: the reference driver failed "
                                                  f"({why}); without --strict it is skipped")
                    skipped.append((name, why))
            finally:
                shutil.rmtree(drawing, ignore_errors=True)
            if len(written) < n and len(skipped) > 2 * n + 10:
                raise RoadGenerationError(f"{len(skipped)} of the roads drawn were not drivable; last: "
                                          f"{skipped[-1][0]}: {skipped[-1][1]}")
            if progress and not check:
                progress(len(written), n, batch[-1][0])
    return GeneratedRoads(written, skipped)


__all__ = ["GENERATOR_VERSION", "GeneratedRoads", "RoadGenerationError", "check_drivable", "generate_road",
           "generate_roads", "road_name"]

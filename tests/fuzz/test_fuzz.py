"""Property fuzzing of every input (issue 15): a typed error or a usable result, never a crash, never
NaN or an out-of-range steering command.

Profiles (tests/conftest.py): ``ci`` (the default, a few hundred to a thousand cases per target) and
``deep`` (10^5 cases per target): ``pytest -m fuzz --hypothesis-profile deep``.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
import math
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from hybridtrack.errors import HybridtrackError
from hybridtrack.lanes.pipeline import LaneProcessor
from hybridtrack.maps.scenario import build_scenario, builtin_names, load_scenario
from hybridtrack.sensors.camera import CameraModel
from hybridtrack.sensors.imu import ImuSample
from hybridtrack.sensors.nmea import GnssFix, NmeaReader
from hybridtrack.trackers import Observation, PurePursuit, Stanley, make_tracker
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

pytestmark = pytest.mark.fuzz
NMEA = Path(__file__).resolve().parents[3] / "shared" / "data" / "nmea"
SLOW = settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large], deadline=None)

weird = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12), st.none(),
                  st.booleans(), st.text(max_size=8), st.lists(st.integers(), max_size=3), st.just({}))


def _limits_ok(cmd) -> None:
    """A command is either none (with a reason) or a finite road-wheel angle within the limit, and
    any speed cap it asks for a finite, non-negative speed."""
    assert cmd.speed is None or (math.isfinite(cmd.speed) and cmd.speed >= 0.0), cmd
    if cmd.steer is None:
        return
    assert math.isfinite(cmd.steer), cmd
    assert abs(cmd.steer) <= CAR.max_steer + 1e-9, cmd


# --- the NMEA reader ---

def _real_sentences() -> list[str]:
    if not NMEA.is_dir():
        return ["$GNGGA,132819.60,4134.49790,N,00231.38213,E,4,12,0.8,64.1,M,49.5,M,1.0,0000*7A"]
    lines = []
    for log in sorted(NMEA.glob("*.log")):
        lines += [ln for ln in log.read_text(encoding="ascii", errors="replace").splitlines() if ln.startswith("$")]
    return lines


REAL = _real_sentences()


def _mutate(line: str, data) -> str:
    chars = list(line)
    for _ in range(data.draw(st.integers(1, 4))):
        op = data.draw(st.sampled_from(["flip", "cut", "insert", "field", "drop"]))
        if not chars:
            break
        k = data.draw(st.integers(0, len(chars) - 1))
        if op == "flip":
            chars[k] = data.draw(st.characters(codec="ascii"))
        elif op == "cut":
            chars = chars[:k]
        elif op == "insert":
            chars.insert(k, data.draw(st.sampled_from([",", "*", "$", "-", "9", ".", "\x00", "N"])))
        elif op == "field":
            chars[k:k] = list(data.draw(st.sampled_from(["1e308", "nan", "-0", "99999999", ",,,", "inf"])))
        else:
            del chars[k]
    return "".join(chars)


@SLOW
@given(data=st.data())
def test_the_nmea_reader_takes_anything_and_counts_what_it_refuses(data):
    reader = NmeaReader()
    kind = data.draw(st.sampled_from(["bytes", "text", "mutated", "real"]))
    if kind == "bytes":
        line = data.draw(st.binary(max_size=120)).decode("latin-1")
    elif kind == "text":
        line = data.draw(st.text(max_size=120))
    else:
        line = data.draw(st.sampled_from(REAL))
        line = _mutate(line, data) if kind == "mutated" else line
    before = reader.rejected + reader.accepted + reader.ignored
    fix = reader.feed(line)
    if fix is not None:
        assert isinstance(fix, GnssFix)
        if fix.has_position:
            assert -90.0 <= fix.lat <= 90.0 and -180.0 <= fix.lon <= 180.0
        assert math.isfinite(fix.hdop) and fix.hdop >= 0.0 and fix.quality in range(0, 10)
    elif line.strip() and not line.strip().startswith("#"):
        assert reader.rejected + reader.accepted + reader.ignored == before + 1  # nothing silently lost


# --- the scenario loader ---

def _roads() -> list[dict]:
    folder = resources.files("hybridtrack.maps") / "scenarios"
    roads = [yaml.safe_load((folder / f"{n}.yaml").read_text()) for n in builtin_names()]
    from hybridtrack.roads.generate import generate_road  # one of each profile, as the generator writes them

    return roads + [generate_road(seed, profile) for seed, profile in ((3, "mixed"), (4, "urban"), (5, "rural"))]


ROADS = [r for r in _roads() if "parts" not in r]  # (a road made of parts names files: mutated as the others)
ROADS.append({**ROADS[0], "faults": [{"kind": "multipath", "at": 3.0, "for": 1.0, "magnitude": 4.0},
                                     {"kind": "camera_dropout", "at": 5.0, "for": 0.5}]})  # the faults: key too


def _mutate_tree(tree, data, depth=0):
    """One mutation somewhere in a YAML tree: a value replaced by anything, a key dropped or added,
    a list emptied or an element duplicated."""
    if isinstance(tree, dict) and tree:
        key = data.draw(st.sampled_from(sorted(tree, key=str)))
        op = data.draw(st.sampled_from(["descend", "replace", "drop", "add"]))
        if op == "descend" and depth < 4:
            tree[key] = _mutate_tree(tree[key], data, depth + 1)
        elif op == "replace":
            tree[key] = data.draw(weird)
        elif op == "drop":
            del tree[key]
        else:
            tree[data.draw(st.text(max_size=6))] = data.draw(weird)
        return tree
    if isinstance(tree, list) and tree:
        k = data.draw(st.integers(0, len(tree) - 1))
        op = data.draw(st.sampled_from(["descend", "empty", "duplicate", "replace"]))
        if op == "descend" and depth < 4:
            tree[k] = _mutate_tree(tree[k], data, depth + 1)
        elif op == "empty":
            return []
        elif op == "duplicate":
            tree.insert(k, copy.deepcopy(tree[k]))
        else:
            tree[k] = data.draw(weird)
        return tree
    return data.draw(weird)


@SLOW
@given(data=st.data())
def test_a_mutated_scenario_loads_or_is_refused_by_name(data):
    tree = copy.deepcopy(data.draw(st.sampled_from(ROADS)))
    for _ in range(data.draw(st.integers(1, 3))):
        tree = _mutate_tree(tree, data)
    try:
        sc = build_scenario(tree, "fuzzed")
    except HybridtrackError as exc:
        assert "fuzzed" in str(exc) or "scenario" in str(exc)  # the error names the file
        return
    hd = sc.hdmap
    for arr in (hd.route.x, hd.route.y, hd.route.yaw, hd.speed_limit, hd.corridor_left, hd.corridor_right):
        assert np.all(np.isfinite(arr))
    assert hd.length > 0.0 and np.all(hd.speed_limit > 0.0)


def test_a_yaml_that_is_not_yaml_is_refused(tmp_path):
    for text in ("name: [unclosed", "\x00\x01", "- just\n- a list", ""):
        path = tmp_path / "bad.yaml"
        path.write_text(text)
        with pytest.raises(HybridtrackError):
            load_scenario(path)


# --- the lane pipeline ---

PROC = LaneProcessor(CameraModel.from_vehicle(CAR))
DTYPES = [np.uint8, np.int16, np.int64, np.float32, np.float64, np.bool_, np.uint16]


@SLOW
@given(data=st.data())
def test_the_lane_pipeline_takes_any_array_and_gives_a_path_or_a_typed_error(data):
    kind = data.draw(st.sampled_from(["right shape", "any shape", "not an array"]))
    if kind == "not an array":
        img = data.draw(weird)
    else:
        shape = (590, 1640) if kind == "right shape" else tuple(data.draw(st.lists(st.integers(0, 700), min_size=0,
                                                                                      max_size=4)))
        dtype = data.draw(st.sampled_from(DTYPES))
        fill = data.draw(st.sampled_from(["zeros", "labels", "noise", "extreme"]))
        rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
        size = int(np.prod(shape)) if shape else 1
        assume(size <= 2_000_000)
        if fill == "zeros":
            img = np.zeros(shape, dtype)
        elif fill == "labels":  # lines of labels 1-4 at random places
            img = np.zeros(shape, dtype)
            if img.ndim == 2 and img.size:
                for lab in range(1, 5):
                    r = rng.integers(0, img.shape[0], 2)
                    img[min(r):max(r) + 1, rng.integers(0, img.shape[1])] = lab
        elif fill == "noise":
            img = rng.integers(0, 6, shape).astype(dtype)
        else:
            img = np.full(shape, data.draw(st.sampled_from([np.nan, np.inf, -1, 255, 1e9])))
            img = img.astype(dtype) if dtype != np.bool_ else img.astype(np.float64)
    try:
        res = PROC.process(img)
    except HybridtrackError:
        return
    assert res.lane_reliability in (0, 1)
    if res.path is not None:
        assert res.path.shape == (31, 2) and np.all(np.isfinite(res.path))


# --- the trackers ---

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e6, 1e6), st.just(0.0))


@SLOW
@given(kind=st.sampled_from(["pp", "stanley"]),
       path=st.one_of(st.lists(st.tuples(numbers, numbers), max_size=40).map(lambda p: np.array(p, dtype=float)),
                      st.lists(st.tuples(st.floats(-50, 80), st.floats(-20, 20)), min_size=0, max_size=40)
                      .map(lambda p: np.array(p, dtype=float)), weird),
       pose=st.one_of(st.tuples(numbers, numbers, numbers), weird), speed=st.one_of(numbers, weird),
       dt=st.one_of(st.none(), numbers, weird))
def test_steer_gives_a_command_within_the_limits_or_a_typed_error(kind, path, pose, speed, dt):
    algo = PurePursuit(CAR) if kind == "pp" else Stanley(CAR)
    try:
        cmd = algo.steer(path, pose, speed, dt)
    except HybridtrackError:
        return
    _limits_ok(cmd)


def _observation(data, t: float, hd) -> Observation:
    r = hd.route
    i = data.draw(st.integers(0, len(r.s) - 1))
    x, y, yaw = float(r.x[i]), float(r.y[i]), float(r.yaw[i])
    gnss = None
    if data.draw(st.booleans()):
        ax, ay = x + math.cos(yaw) * CAR.gnss_x, y + math.sin(yaw) * CAR.gnss_x
        jitter = data.draw(st.one_of(st.just(0.0), st.floats(-50, 50), st.sampled_from([math.nan, math.inf])))
        gnss = GnssFix(time_of_day=t, lat=35.7, lon=128.45, quality=data.draw(st.sampled_from([0, 1, 2, 4, 5])),
                       hdop=data.draw(st.sampled_from([0.7, 2.9, 3.1, 99.9])), satellites=12,
                       stamp=t - data.draw(st.sampled_from([0.0, 0.05, 1.0, 10.0])), utm=(ax + jitter, ay))
    imu = None
    if data.draw(st.booleans()):
        imu = ImuSample(stamp=t - data.draw(st.sampled_from([0.0, 0.01, 5.0])),
                        yaw=yaw + data.draw(st.one_of(st.floats(-0.5, 0.5), st.just(math.nan))),
                        yaw_rate=data.draw(st.one_of(st.floats(-2, 2), st.just(math.inf))))
    lanes = None
    if data.draw(st.booleans()):
        base = PROC.process(np.zeros((590, 1640), np.uint8))  # a real LaneResult, then its path replaced
        kind = data.draw(st.sampled_from(["straight", "none", "nan", "short", "far"]))
        xs = np.linspace(3.0, 30.0, 31)
        path = {"straight": np.column_stack([xs, np.zeros(31)]), "none": None,
                "nan": np.column_stack([xs, np.full(31, np.nan)]), "short": np.zeros((1, 2)),
                "far": np.column_stack([xs, np.full(31, 40.0)])}[kind]
        res = dataclasses.replace(base, path=path, lane_reliability=data.draw(st.sampled_from([0, 1])),
                                  offset_at_vehicle=0.0 if path is not None else None,
                                  stamp=t - data.draw(st.sampled_from([0.0, 0.03, 2.0])))
        lanes = res
    speed = data.draw(st.one_of(st.floats(0, 30), st.sampled_from([math.nan, -5.0, math.inf, 1e9])))
    angle = data.draw(st.one_of(st.none(), st.floats(-0.7, 0.7), st.sampled_from([math.nan, math.inf, 1e300])))
    return Observation(t=t, speed=speed, gnss=gnss, imu=imu, lanes=lanes,
                       last_steer=data.draw(st.one_of(st.floats(-0.6, 0.6), st.just(math.nan))), steer_angle=angle)


@functools.cache
def _hdmap(name: str):
    """A scene's map, loaded once: the trackers only read it, and loading it each case took most of the time."""
    return load_scenario(name).hdmap


@SLOW
@given(data=st.data(), name=st.sampled_from(["pp-vision", "pp-gps", "stanley-gps", "hybrid-paper", "hybrid",
                                             "stanley-plus", "pp-plus", "pp-plus-vision", "mpc-gps"]))
def test_every_tracker_and_the_observer_on_random_observation_sequences(data, name):
    hd = _hdmap(data.draw(st.sampled_from(["straight", "roundabout"])))
    trk = make_tracker(name, CAR, hd)
    trk.reset(0.0)
    t = 0.0
    for _ in range(data.draw(st.integers(1, 12))):
        t += data.draw(st.sampled_from([0.05, 0.05, 0.0, 1.0, 0.01]))
        try:
            cmd = trk.command(_observation(data, t, hd))
        except HybridtrackError:
            continue
        _limits_ok(cmd)


# --- the fault injector ---

@SLOW
@given(data=st.data())
def test_any_valid_fault_schedule_keeps_every_measurement_finite(data):
    from hybridtrack.faults import KINDS, Fault, FaultError, FaultInjector
    from hybridtrack.sensors.imu import ImuSample

    number = st.one_of(weird, st.floats(0.0, 700.0), st.floats(0.0, 10.0))
    faults = []
    for _ in range(data.draw(st.integers(0, 6))):
        # an impossible event is refused by name: the property is on those that are accepted
        with contextlib.suppress(FaultError):
            faults.append(Fault(data.draw(st.sampled_from(list(KINDS))), data.draw(number), data.draw(number),
                                data.draw(number)))
    inj = FaultInjector(faults, data.draw(st.integers(0, 2**31)), data.draw(st.text(max_size=8)))
    for t in data.draw(st.lists(st.floats(0.0, 700.0), min_size=1, max_size=5)):
        tamper = inj.gnss(t)
        if tamper is not None:
            assert all(math.isfinite(v) for v in tamper.offset)
        lines, late = inj.nmea(t, ["$GPGGA,030000.00,,,,,0,00,99.9,,M,,M,,*6E"])
        assert math.isfinite(late) and late >= 0.0 and len(lines) == 1
        assert math.isfinite(inj.imu(t, ImuSample(t, 0.3, 0.0)).yaw)
        assert math.isfinite(inj.wheel(t, 10.0)) and inj.wheel(t, 10.0) >= 0.0
        delay, rate = inj.actuator(t)
        assert delay >= 0.0 and 0.0 <= rate <= 1.0

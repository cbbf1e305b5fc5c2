"""The bag's topics, message types and frames (docs/recording.md), on rosbags' ROS 2 Humble types.

Standard messages wherever one exists; two of our own (``hybridtrack_msgs``) for a tracker's
command and the observer's choice, and ``nmea_msgs/msg/Sentence`` (the ROS NMEA driver's) for the
receiver's sentences. Their definitions travel inside every MCAP file, so any reader decodes them.
"""

from __future__ import annotations

import functools
import math
import struct
from dataclasses import dataclass

import numpy as np

SENTENCE = "nmea_msgs/msg/Sentence"
COMMAND = "hybridtrack_msgs/msg/SteeringCommand"
CHOICE = "hybridtrack_msgs/msg/ObserverChoice"
OUR_TYPES = {
    SENTENCE: "std_msgs/Header header\nstring sentence\n",
    COMMAND: "std_msgs/Header header\nstring tracker\nstring source\nbool ok\nfloat64 steer\nstring reason\n",
    CHOICE: "std_msgs/Header header\nstring active\nbool gps_reliable\nbool complex_road\nbool lane_reliable\n",
}
# Autoware's vehicle interface as other stacks record it (replay reads them; the comma2k19 import writes
# them): the definitions of autoware_vehicle_msgs and of its predecessor autoware_auto_vehicle_msgs, the same
# fields under both names. SteeringReport carries a bare stamp, not a header.
_STEERING_REPORT = "builtin_interfaces/Time stamp\nfloat32 steering_tire_angle\n"
_VELOCITY_REPORT = ("std_msgs/Header header\nfloat32 longitudinal_velocity\nfloat32 lateral_velocity\n"
                    "float32 heading_rate\n")
AUTOWARE_TYPES = {f"{pkg}/msg/{name}": text for pkg in ("autoware_vehicle_msgs", "autoware_auto_vehicle_msgs")
                  for name, text in (("SteeringReport", _STEERING_REPORT), ("VelocityReport", _VELOCITY_REPORT))}


@dataclass(frozen=True)
class Topics:
    """Topic names; a recorded drive of another stack names its own (``replay --topic``)."""

    nmea: str = "/gnss/nmea"
    fix: str = "/gnss/fix"
    imu: str = "/imu/data"
    imu_rpy: str = "/imu/rpy"
    labels: str = "/camera/lane_labels/compressed"
    image: str = "/camera/image/compressed"
    camera_info: str = "/camera/camera_info"
    wheel: str = "/vehicle/wheel_speed"
    steering: str = "/vehicle/steering_cmd"
    commands: str = "/hybridtrack/commands"
    choice: str = "/hybridtrack/observer"
    vision_path: str = "/hybridtrack/vision_path"
    gps_path: str = "/hybridtrack/gps_path"
    map: str = "/map/lanes"
    tf: str = "/tf"
    truth: str = "/truth/pose"
    run: str = "/hybridtrack/run"


TOPICS = Topics()
MAP_FRAME, BASE_FRAME, CAMERA_FRAME = "map", "base_link", "camera"


@functools.cache
def typestore():
    """rosbags' ROS 2 Humble type store with our three types registered (one per process: it
    compiles each type's serializer on first use)."""
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    except ImportError as exc:
        from hybridtrack.errors import HybridtrackError

        raise HybridtrackError("ROS 2 bags need the rosbags package: pip install 'hybridtrack[bags]'") from exc
    store = get_typestore(Stores.ROS2_HUMBLE)
    for name, text in {**OUR_TYPES, **AUTOWARE_TYPES}.items():
        store.register(get_types_from_msg(text, name))
    return store


def stamp(store, t: float):
    """A builtin_interfaces/Time of t seconds (rounded to the nanosecond)."""
    ns = round(t * 1e9)
    return store.types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(store, t: float, frame: str):
    return store.types["std_msgs/msg/Header"](stamp=stamp(store, t), frame_id=frame)


def seconds(time_msg) -> float:
    return time_msg.sec + time_msg.nanosec * 1e-9


_NUMPY = {"float64": "f8", "float32": "f4", "int8": "i1", "uint8": "u1", "int16": "i2", "uint16": "u2",
          "int32": "i4", "uint32": "u4", "int64": "i8", "uint64": "u8", "octet": "u1", "char": "u1", "byte": "u1"}


def new(store, typename: str, **given):
    """A message of ``typename`` with the fields given and every other at its zero value."""
    makers = _DEFAULTS.get((id(store), typename))
    if makers is None:
        makers = _DEFAULTS[(id(store), typename)] = _defaults(store, typename)
    return store.types[typename](**{name: given[name] if name in given else make() for name, make in makers})


_DEFAULTS: dict = {}


def _defaults(store, typename: str) -> list:
    """Per field of the type: (name, a callable that makes its zero value)."""
    out = []
    for name, (kind, spec) in store.fielddefs[typename][1]:
        if kind.name == "NAME":
            out.append((name, lambda sub=spec: new(store, sub)))
        elif kind.name == "BASE":
            value = "" if spec[0] == "string" else False if spec[0] == "bool" else 0
            out.append((name, lambda value=value: value))
        else:  # an array or a sequence
            (sub_kind, sub), size = spec
            n = size if kind.name == "ARRAY" else 0
            if sub_kind.name == "BASE" and sub[0] in _NUMPY:
                out.append((name, lambda n=n, dtype=_NUMPY[sub[0]]: np.zeros(n, dtype=dtype)))
            else:
                out.append((name, lambda n=n, sub=sub: [new(store, sub) for _ in range(n)]))
    return out


class Cdr:
    """A little-endian CDR writer for the messages written every tick (the vehicle bus, the IMU,
    the trackers' commands, the receiver's sentences): rosbags' generic serializer costs ~40 us a
    message, this a few, with the same bytes (tests/bags). Fields are appended in their
    definition's order."""

    __slots__ = ("buf",)

    def __init__(self):
        self.buf = bytearray(b"\x00\x01\x00\x00")  # CDR little-endian encapsulation

    def _align(self, n: int) -> None:
        pad = -(len(self.buf) - 4) % n
        if pad:
            self.buf += _ZEROS[pad]

    def header(self, t: float, frame: str) -> Cdr:
        ns = round(t * 1e9)
        self._align(4)
        self.buf += _STRUCT_II.pack(ns // 1_000_000_000, ns % 1_000_000_000)
        self.buf += _encoded(frame)
        return self

    def string(self, text: str) -> Cdr:
        self._align(4)
        self.buf += _encoded(text)
        return self

    def count(self, n: int) -> Cdr:  # a sequence's length
        self._align(4)
        self.buf += _STRUCT_I.pack(n)
        return self

    def boolean(self, *values: bool) -> Cdr:
        self.buf += bytes(bool(v) for v in values)
        return self

    def floats(self, *values: float) -> Cdr:
        self._align(8)
        packer = _FLOATS.get(len(values))
        if packer is None:
            packer = _FLOATS[len(values)] = struct.Struct(f"<{len(values)}d")
        self.buf += packer.pack(*values)
        return self

    def scalar(self, code: str, value) -> Cdr:
        """One integer field: ``code`` as in ``struct`` (b int8, B uint8, H uint16, i int32 ...)."""
        size = struct.calcsize(code)
        self._align(size)
        self.buf += struct.pack("<" + code, value)
        return self

    def poses(self, t: float, frame: str, xy: np.ndarray) -> Cdr:
        """A PoseStamped sequence (nav_msgs/Path's poses) at the points ``xy``, yaw 0, all stamped
        ``t`` in ``frame``: the first through the writer, the others (each of one layout, eight-byte
        aligned) as rows of one array."""
        n = len(xy)
        self.count(n)
        if n == 0:
            return self
        self.header(t, frame).floats(float(xy[0, 0]), float(xy[0, 1]), 0.0, 0.0, 0.0, 0.0, 1.0)
        if n > 1:  # here the body is eight-byte aligned (it ends in a float64), as at a fresh writer's start
            row_bytes = Cdr().header(t, frame).floats(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0).bytes()[4:]
            rows = np.tile(np.frombuffer(row_bytes, dtype=np.uint8), (n - 1, 1))
            values = rows[:, len(row_bytes) - 56 :].view(np.float64)
            values[:, 0], values[:, 1] = xy[1:, 0], xy[1:, 1]
            self.buf += rows.tobytes()
        return self

    def octets(self, data: bytes) -> Cdr:  # a uint8[] sequence
        self._align(4)
        self.buf += _STRUCT_I.pack(len(data))
        self.buf += data
        return self

    def bytes(self) -> bytes:
        return bytes(self.buf)


def _stamped_head(frame: str) -> tuple[str, bytes]:
    """The ``struct`` format of a CDR Header in ``frame`` up to the eight-byte aligned body (the
    encapsulation, seconds, nanoseconds, the frame id's length and bytes, the padding), and the id."""
    name = frame.encode() + b"\x00"
    return f"<4siII{len(name)}s{-(12 + len(name)) % 8}x", name


def stamped(t: float, frame: str, *values: float) -> bytes:
    """The CDR bytes of a message that is a Header and float64s (an IMU sample, a twist, a pose
    stamped), in one pack: the same bytes as ``Cdr().header(t, frame).floats(*values)``."""
    key = (frame, len(values))
    packer = _STAMPED.get(key)
    if packer is None:
        head, name = _stamped_head(frame)
        packer = _STAMPED[key] = struct.Struct(f"{head}{len(values)}d"), name
    ns = round(t * 1e9)
    return packer[0].pack(b"\x00\x01\x00\x00", ns // 1_000_000_000, ns % 1_000_000_000, len(packer[1]), packer[1],
                          *values)


# after an Imu's yaw rate: its covariance, the linear acceleration and its covariance (element 0 = -1: no linear
# acceleration in this message, as sensor_msgs/Imu defines)
_IMU_TAIL = bytes(96) + struct.pack("<d", -1.0) + bytes(64)


def imu_yaw(t: float, frame: str, yaw: float, yaw_rate: float) -> bytes:
    """The CDR bytes of a sensor_msgs/Imu with an orientation of yaw only and a yaw rate, in one pack:
    the same bytes as ``stamped`` of all its 37 floats (tests/bags)."""
    packer = _IMUS.get(frame)
    if packer is None:
        head, name = _stamped_head(frame)
        packer = _IMUS[frame] = struct.Struct(f"{head}16xdd72x16xd{len(_IMU_TAIL)}s"), name
    ns = round(t * 1e9)
    return packer[0].pack(b"\x00\x01\x00\x00", ns // 1_000_000_000, ns % 1_000_000_000, len(packer[1]), packer[1],
                          math.sin(yaw / 2), math.cos(yaw / 2), yaw_rate, _IMU_TAIL)


def command(t: float, frame: str, tracker: str, source: str, ok: bool, steer: float, reason: str) -> bytes:
    """The CDR bytes of a hybridtrack_msgs/SteeringCommand: the same as the Cdr writer's, from a
    layout made once for its strings (only the stamp and the angle change from cycle to cycle)."""
    key = (frame, tracker, source, bool(ok), reason)
    packer = _COMMANDS.get(key)
    if packer is None:
        head = Cdr().header(0.0, frame).string(tracker).string(source).boolean(ok)
        head._align(8)
        tail = _encoded(reason)  # eight-byte aligned after the angle: no padding before it
        packer = (struct.Struct(f"<4siI{len(head.buf) - 12}sd{len(tail)}s"), bytes(head.buf[12:]), tail)
        if len(_COMMANDS) < 4096:  # (reasons with numbers in them could be many)
            _COMMANDS[key] = packer
    ns = round(t * 1e9)
    return packer[0].pack(b"\x00\x01\x00\x00", ns // 1_000_000_000, ns % 1_000_000_000, packer[1], steer, packer[2])


def choice(t: float, frame: str, active: str, gps: bool, complex_road: bool, lanes: bool) -> bytes:
    """The CDR bytes of a hybridtrack_msgs/ObserverChoice (the Cdr writer's), its layout made once."""
    key = (frame, active, bool(gps), bool(complex_road), bool(lanes))
    packer = _CHOICES.get(key)
    if packer is None:
        body = Cdr().header(0.0, frame).string(active).boolean(gps, complex_road, lanes).bytes()
        packer = _CHOICES[key] = (struct.Struct(f"<4siI{len(body) - 12}s"), body[12:])
    ns = round(t * 1e9)
    return packer[0].pack(b"\x00\x01\x00\x00", ns // 1_000_000_000, ns % 1_000_000_000, packer[1])


def _encoded(text: str) -> bytes:
    """A CDR string: its length with the NUL, the UTF-8 bytes, the NUL (the short ones cached:
    frame ids, tracker names)."""
    out = _STRINGS.get(text)
    if out is None:
        data = text.encode() + b"\x00"
        out = _STRUCT_I.pack(len(data)) + data
        if len(text) <= 64 and len(_STRINGS) < 4096:
            _STRINGS[text] = out
    return out


_STRUCT_II = struct.Struct("<iI")
_STRUCT_I = struct.Struct("<I")
_FLOATS: dict[int, struct.Struct] = {}
_STRINGS: dict[str, bytes] = {}
_STAMPED: dict[tuple[str, int], tuple[struct.Struct, bytes]] = {}
_COMMANDS: dict[tuple, tuple[struct.Struct, bytes, bytes]] = {}
_IMUS: dict[str, tuple[struct.Struct, bytes]] = {}
_CHOICES: dict[tuple, tuple[struct.Struct, bytes]] = {}
_ZEROS = [b"\x00" * n for n in range(8)]

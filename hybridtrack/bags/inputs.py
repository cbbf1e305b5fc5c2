"""What replay reads from a bag of any stack (SPEC section 13): each input's topic, found by its
name or by its type, and each standard message turned into our measurement (docs/recording.md).

Topics. The keys of ``replay --topic`` and the types each accepts (``KEYS``):

| input | key | types |
|---|---|---|
| GNSS | ``nmea`` or ``fix`` | ``nmea_msgs/msg/Sentence``; ``sensor_msgs/msg/NavSatFix`` |
| IMU | ``imu`` (+ ``imu_rpy``) | ``sensor_msgs/msg/Imu`` (+ our ``geometry_msgs/msg/Vector3Stamped`` grid yaw) |
| wheel speed | ``wheel`` | ``geometry_msgs/msg/TwistStamped``, ``nav_msgs/msg/Odometry``, ``VelocityReport`` |
| driven steering | ``steering`` | ``hybridtrack_msgs/msg/SteeringCommand``, ``SteeringReport`` |
| camera | ``labels`` or ``image`` | ``sensor_msgs/msg/CompressedImage`` (our label images; a camera's images) |

(``VelocityReport`` and ``SteeringReport``: Autoware's, under ``autoware_vehicle_msgs`` and
``autoware_auto_vehicle_msgs``, registered in bags/messages.py.)

A key's topic is, in this order: the one ``--topic KEY=NAME`` chooses (it must exist and have an
accepted type); the topic of our own name (``Topics``), where the bag has it (a simulator bag
replays exactly as recorded); else the one topic of the bag with an accepted type. Two or more of
them is a ``BagError`` that lists them and the ``--topic`` to pass. GNSS prefers NMEA (it carries
the fix quality, the HDOP and the Doppler course) to a NavSatFix. Two keys are found by name only:
``labels`` (the label images are ours: no other stack writes them) and ``imu_rpy``, our simulator's
grid yaw, read only from a bag our recorder wrote or where ``--topic imu_rpy=`` names it (another
stack's ``Vector3Stamped`` may hold anything, degrees included).

NavSatFix -> fix quality and HDOP (``navsat_fix``), one rule. The horizontal sigma is
sigma_h = sqrt((C_ee + C_nn) / 2) from the position covariance C [m^2] (u-blox's hAcc, or
nmea_navsat_driver's (HDOP x EPE)^2, each on both diagonal entries, give sigma_h back); then

| status | covariance | GGA quality | HDOP |
|---|---|---|---|
| NO_FIX (-1), or lat/lon not finite | any | 0, no position (counted) | 99.9 |
| FIX (0) | known | 1 | sigma_h / 1.5 m |
| SBAS (1) | known | 2 | sigma_h / 1.5 m |
| GBAS (2) | known, sigma_h <= 0.10 m | 4 (RTK fixed) | sigma_h / 1.5 m |
| GBAS (2) | known, sigma_h > 0.10 m | 5 (RTK float) | sigma_h / 1.5 m |
| any | UNKNOWN (type 0) | as above, GBAS -> 4 | 1.0 |
| any | a variance NaN or negative (counted) | as above, GBAS -> 5 | 99.9 |

GBAS covers every ground-based correction, RTK fixed, RTK float and code DGPS alike; the sigma
tells them apart: a fixed solution is 1-3 cm (SPEC section 3: 0.010 m + 1 ppm CEP), a float or
code-differential one decimetres to metres, so 0.10 m separates them with margin. HDOP =
sigma_h / 1.5 m, a receiver's 1-sigma per unit of HDOP for a plain fix (a NavSatFix cannot carry
both a quality and an HDOP: our recorder's, written as nmea_navsat_driver does with an EPE per
quality, does not give its HDOP back, which its NMEA carries); an RTK fix's sigma gives an HDOP far
below Table 2's 3, so a GBAS
fix of a real RTK receiver with a small sigma is reliable for the observer. A fix whose covariance
is UNKNOWN claims no HDOP: it gets 1.0, the dilution of an ideal geometry, so its status alone
speaks (GBAS -> RTK fixed, reliable); 99.9 there would block a GBAS fix forever. A covariance
that claims to be known and is not finite or negative claims nothing we can use: the fix is
counted and never reliable.

IMU orientation -> grid yaw (``enu_yaw``). A ROS orientation is ENU from true east (REP 103), of
any roll and pitch: its yaw is the Z of the ZYX (yaw, pitch, roll) angles,

    yaw_true = atan2(2 (w z + x y), w^2 + x^2 - y^2 - z^2)

(the usual 1 - 2 (y^2 + z^2) in the denominator for a unit quaternion; this form is the same
there and does not change with the quaternion's scale). Replay turns it to the grid with
``geo.true_to_grid_yaw(yaw_true, gamma)``, gamma the meridian convergence at the latest fix in the
map's zone (the map's origin before the first fix). A quaternion whose norm is off 1 by more than
``QUATERNION_TOLERANCE`` or that is not finite is a bad sample: counted and not used (one bad
sample among good ones is a glitch); where no sample of the topic has a usable orientation, the
fault is constant and replay raises a ``BagError`` naming the topic. An IMU that gives no
orientation (``orientation_covariance[0] = -1``, sensor_msgs/Imu: a gyro alone) is never read as
a yaw: the trackers that need an absolute yaw (``needs`` has "imu") are listed as not run, with
that reason, and the others run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from hybridtrack.bags.messages import AUTOWARE_TYPES, COMMAND, SENTENCE, Topics
from hybridtrack.errors import HybridtrackError
from hybridtrack.geo import fix_to_utm

NAVSATFIX = "sensor_msgs/msg/NavSatFix"
IMU = "sensor_msgs/msg/Imu"
RPY = "geometry_msgs/msg/Vector3Stamped"
IMAGE = "sensor_msgs/msg/CompressedImage"
TWIST = "geometry_msgs/msg/TwistStamped"
ODOMETRY = "nav_msgs/msg/Odometry"
VELOCITY_REPORTS = tuple(t for t in AUTOWARE_TYPES if t.endswith("/VelocityReport"))
STEERING_REPORTS = tuple(t for t in AUTOWARE_TYPES if t.endswith("/SteeringReport"))
RUN = "std_msgs/msg/String"

KEYS: dict[str, tuple[str, ...]] = {  # the keys of --topic and the message types each accepts
    "nmea": (SENTENCE,), "fix": (NAVSATFIX,), "imu": (IMU,), "imu_rpy": (RPY,), "labels": (IMAGE,), "image": (IMAGE,),
    "wheel": (TWIST, ODOMETRY, *VELOCITY_REPORTS), "steering": (COMMAND, *STEERING_REPORTS)}
BY_NAME_ONLY = frozenset({"labels", "imu_rpy"})
ROLES = {"gnss": "a GNSS fix", "imu": "an IMU", "camera": "a camera", "wheel": "a wheel speed",
         "steering": "a driven steering"}

RTK_SIGMA = 0.10  # [m] a GBAS fix with a horizontal sigma at or below this is RTK fixed (GGA 4)
UERE = 1.5  # [m] HDOP = sigma_h / UERE, a plain fix's 1-sigma per unit of HDOP
UNKNOWN_HDOP = 1.0  # [-] the HDOP of a fix that claims none (covariance UNKNOWN): its status alone speaks
NO_HDOP = 99.9  # [-] no usable HDOP (as a GGA without one)
QUATERNION_TOLERANCE = 1e-3  # [-] | |q| - 1 | beyond this: not a unit quaternion (float32 rounding is 1e-7)
COV_UNKNOWN = 0  # sensor_msgs/NavSatFix COVARIANCE_TYPE_UNKNOWN
GBAS, SBAS, FIX, NO_FIX = 2, 1, 0, -1  # sensor_msgs/NavSatStatus


class BagError(HybridtrackError):
    """A bag that cannot be read, or lacks what a tracker needs (names the topics it has)."""


@dataclass(frozen=True)
class Inputs:
    """The topic replay reads for each key (absent: none in the bag), and the input each key feeds."""

    topics: dict[str, str]  # key -> topic
    found_by: dict[str, str]  # key -> "--topic", "name" or "type"
    gnss: str | None  # "nmea", "fix" or None
    camera: str  # "labels" or "image"

    def topic(self, key: str) -> str | None:
        return self.topics.get(key)

    def describe(self, role: str, names: Topics) -> str:
        """What a missing input would be: its topic names and types."""
        keys = {"gnss": ("nmea", "fix"), "imu": ("imu",), "camera": (self.camera,), "wheel": ("wheel",),
                "steering": ("steering",)}[role]
        if all(k in BY_NAME_ONLY for k in keys):
            return ", ".join(getattr(names, k) for k in keys)
        kinds = [t for k in keys for t in KEYS[k]]
        return (f"{ROLES[role]} ({' or '.join(getattr(names, k) for k in keys)}, or the one topic of type "
                f"{_either(kinds)})")


def _either(kinds: list[str]) -> str:
    return kinds[0] if len(kinds) == 1 else ", ".join(kinds[:-1]) + " or " + kinds[-1]


def find_inputs(path, types: dict[str, str], names: Topics, chosen: dict[str, str], perception: str,
                ours: bool, roles: set[str], optional: frozenset[str] = frozenset()) -> Inputs:
    """Each key's topic by the rule of the module's docstring, for the ``roles`` looked for (of
    ``ROLES``). ``types``: the bag's topics and their types; ``chosen``: the ``--topic`` choices;
    ``ours``: the bag is one our recorder wrote; ``optional``: roles whose topics are read if they
    are there but that are not worth an error (several candidates: none taken)."""
    for key, topic in chosen.items():
        if key not in KEYS:
            raise BagError(f"--topic {key}={topic}: {key!r} is not a key; keys: {', '.join(KEYS)}")
        if topic not in types:
            raise BagError(f"--topic {key}={topic}: bag {path} has no such topic; "
                           f"its topics: {', '.join(sorted(types))}")
    camera = "image" if perception == "enet" else "labels"
    found: dict[str, str] = {}
    how: dict[str, str] = {}

    def take(key: str, allow_type: bool = True, role: str = "") -> bool:
        try:
            topic, by = _find(path, key, types, names, chosen, exclude={names.labels} if key == "image" else set(),
                              allow_type=allow_type and key not in BY_NAME_ONLY)
        except BagError:
            if role not in optional or key in chosen:
                raise
            topic = by = None
        if topic is not None:
            found[key], how[key] = topic, by
        return topic is not None

    gnss = None
    if "gnss" in roles:
        if "nmea" in chosen or ("fix" not in chosen and names.nmea in types):
            gnss = "nmea" if take("nmea", role="gnss") else None
        elif "fix" in chosen or names.fix in types:
            gnss = "fix" if take("fix", role="gnss") else None
        else:
            gnss = "nmea" if take("nmea", role="gnss") else "fix" if take("fix", role="gnss") else None
    if "imu" in roles:
        take("imu", role="imu")
        if "imu_rpy" in chosen or (ours and "imu" in found):
            take("imu_rpy", allow_type=False, role="imu")
    if "camera" in roles:
        take(camera, role="camera")
    for role in ("wheel", "steering"):
        if role in roles:
            take(role, role=role)
    keys_of: dict[str, str] = {}
    for key, topic in found.items():
        if topic in keys_of:
            raise BagError(f"bag {path}: {keys_of[topic]} and {key} are both {topic}")
        keys_of[topic] = key
    return Inputs(found, how, gnss, camera)


def _find(path, key: str, types: dict[str, str], names: Topics, chosen: dict[str, str], exclude: set[str],
          allow_type: bool) -> tuple[str | None, str]:
    accepted = KEYS[key]
    topic, by = (chosen[key], "--topic") if key in chosen else (getattr(names, key), "name")
    if topic in types:
        if types[topic] not in accepted:
            raise BagError(f"bag {path}: {topic} ({key}) is {types[topic]}, not {_either(list(accepted))}")
        return topic, by
    if key in chosen or not allow_type:
        return None, by
    candidates = sorted(t for t, kind in types.items() if kind in accepted and t not in exclude)
    if len(candidates) > 1:
        raise BagError(f"bag {path}: {len(candidates)} topics could be {key} ({_either(list(accepted))}): "
                       f"{', '.join(candidates)}; choose one with --topic {key}=NAME")
    return (candidates[0], "type") if candidates else (None, "type")


def stamp_of(msg):
    """The message's header stamp (a SteeringReport's bare stamp), a builtin_interfaces/Time; None without one."""
    return getattr(getattr(msg, "header", None), "stamp", None) or getattr(msg, "stamp", None)


def stamp_ns(msg) -> int | None:
    """The message's header stamp (a SteeringReport's bare stamp) [ns], None without one."""
    st = stamp_of(msg)
    return None if st is None else st.sec * 1_000_000_000 + st.nanosec


def wheel_speed(msg, kind: str) -> float:
    """[m/s] forward: TwistStamped twist.linear.x, Odometry twist.twist.linear.x, VelocityReport
    longitudinal_velocity."""
    if kind == TWIST:
        return float(msg.twist.linear.x)
    if kind == ODOMETRY:
        return float(msg.twist.twist.linear.x)
    return float(msg.longitudinal_velocity)


def driven_steer(msg, kind: str) -> float:
    """[rad] road-wheel angle: our SteeringCommand's steer, a SteeringReport's steering_tire_angle."""
    return float(msg.steer) if kind == COMMAND else float(msg.steering_tire_angle)


def navsat_fix(msg, t: float, zone: int, time_of_day: float | None = None):
    """A NavSatFix as our GnssFix stamped ``t`` [s] (its header stamp on replay's clock), by the rule
    of the module's docstring, and what was wrong with it (a count's name, or None).
    ``time_of_day`` [s, UTC]: the stamp's (default: t's)."""
    from hybridtrack.sensors.nmea import GnssFix

    status = int(msg.status.status)
    problem = None
    if status not in (NO_FIX, FIX, SBAS, GBAS):
        status, problem = NO_FIX, "NavSatFix status not NavSatStatus's"
    elif status == NO_FIX:
        problem = "NavSatFix NO_FIX"
    elif not (math.isfinite(msg.latitude) and math.isfinite(msg.longitude)):
        status, problem = NO_FIX, "NavSatFix position not finite"
    cov = msg.position_covariance
    var_e, var_n = float(cov[0]), float(cov[4])
    known = int(msg.position_covariance_type) != COV_UNKNOWN
    valid = not known or (math.isfinite(var_e) and math.isfinite(var_n) and var_e >= 0.0 and var_n >= 0.0)
    if status == NO_FIX:
        quality, hdop = 0, NO_HDOP
    else:
        sigma = math.sqrt((var_e + var_n) / 2.0) if known and valid else math.nan
        hdop = UNKNOWN_HDOP if not known else sigma / UERE if valid else NO_HDOP
        rtk = not known or (valid and sigma <= RTK_SIGMA)
        quality = {FIX: 1, SBAS: 2, GBAS: 4 if rtk else 5}[status]
        if not valid:
            problem = "NavSatFix covariance not finite or negative"
    ok = quality > 0
    tod = (t if time_of_day is None else time_of_day) % 86400.0
    fix = GnssFix(time_of_day=tod, lat=float(msg.latitude) if ok else None, lon=float(msg.longitude) if ok else None,
                  quality=quality, hdop=hdop, satellites=0, stamp=t)
    return (replace(fix, utm=fix_to_utm(fix, zone)) if ok else fix), problem


def enu_yaw(q) -> float | None:
    """The yaw [rad, from true east] of an orientation quaternion of any tilt (ZYX angles), None for
    a quaternion that is not finite or not of unit norm within ``QUATERNION_TOLERANCE``."""
    x, y, z, w = float(q.x), float(q.y), float(q.z), float(q.w)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not (math.isfinite(norm) and abs(norm - 1.0) <= QUATERNION_TOLERANCE):
        return None
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def gyro_only(msg) -> bool:
    """An Imu without orientation (orientation_covariance[0] = -1, as sensor_msgs/Imu defines)."""
    return float(msg.orientation_covariance[0]) == -1.0


def imu_orientation(path, topic: str, msgs: list) -> str | None:
    """Whether the IMU topic's samples give a yaw: None where some do; the reason where none
    has an orientation (a gyro alone, the trackers needing a yaw are not run); a BagError where
    every orientation given is broken (a constant fault)."""
    given = [m for m in msgs if not gyro_only(m)]
    if msgs and not given:
        return f"{topic} is gyro-only (orientation_covariance[0] = -1): no absolute yaw"
    if given and all(enu_yaw(m.orientation) is None for m in given):
        q = given[0].orientation
        raise BagError(f"IMU topic {topic}: none of its {len(given)} orientations is a unit quaternion (first: x "
                       f"{q.x}, y {q.y}, z {q.z}, w {q.w}); an IMU without orientation sets "
                       "orientation_covariance[0] = -1 (sensor_msgs/Imu)")
    return None

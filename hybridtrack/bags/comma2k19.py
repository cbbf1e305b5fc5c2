"""A comma2k19 segment as a ROS 2 bag in standard types, as another stack records a drive.

comma2k19 (commaai/comma2k19) keeps each minute of driving as a folder of numpy arrays without a
file extension, every time in seconds of the device's boot clock (``../shared/data/comma2k19``'s
README has the layout). ``import_segment`` writes one ROS 2 bag (MCAP storage) of it, the topic
names those of style ``standard`` (standard ROS types wherever one exists) or ``autoware``
(Autoware's vehicle interface):

- GNSS: ``sensor_msgs/NavSatFix`` from laika's poses or the u-blox fixes, on
  ``/sensing/gnss/fix`` (``/sensing/gnss/ublox/nav_sat_fix``);
- IMU: ``sensor_msgs/Imu`` (REP 103: ENU, the body FLU) from laika's orientation and the gyro, on
  ``/sensing/imu/imu_data``;
- wheel speed: ``geometry_msgs/TwistStamped`` on ``/vehicle/status/twist``
  (``autoware_vehicle_msgs/VelocityReport`` on ``/vehicle/status/velocity_status``) from CAN;
- driven steering: ``autoware_vehicle_msgs/SteeringReport`` on ``/vehicle/status/steering_status``
  from CAN (no standard ROS message carries a steering angle).

The bag's metadata (rosbag2's ``custom_data``) names the vehicle (``hybridtrack.vehicle``), the
segment and the poses.

Clock. The bag runs on UTC, so its times are real: a pose's GPS week and seconds
(``frame_gps_times``) give UTC = GPS epoch + 604800 week + seconds - (GPS - UTC), the leap
seconds (18 s since 2017), and the boot clock's offset to UTC is the median of UTC - boot time
over the poses (it must hold within 1 ms over the segment: one clock). Every boot time t is
written as t + offset.

Times. A message's header stamp is when it was measured, its log time when it was logged: for
laika's poses, the gyro and the CAN bus both are the file's time (the processed log keeps no
other); for a u-blox fix the header stamp is the fix's own UTC measurement time and its log time
the processed log's t (about 0.2 s later: the receiver's latency).

GNSS, ``--poses laika`` (default): the fused pose's ECEF position to latitude, longitude and
height above the WGS 84 ellipsoid (NavSatFix's altitude) with pyproj (EPSG:4978 -> EPSG:4979),
status GBAS (RTK-class: comma's laika fuses raw GNSS and the IMU to decimetres), service GPS,
covariance APPROXIMATED diag(0.1^2, 0.1^2, 0.2^2) m^2 (east, north, up): the dataset claims
decimetre poses and gives no accuracy per pose. ``--poses ublox``: the receiver's own fixes,
status FIX, covariance UNKNOWN (the processed log has no fix quality and no accuracy); a fix at
latitude and longitude 0 is a fix without a position (left out, counted).

IMU. The device frame is (forward, right, down) and the dataset's quaternion (w, x, y, z) turns
a device vector into ECEF: ``R_ecef_frd``. In the ENU frame of the pose's own point (x true
east, y true north, z up; REP 103 and 105) the device, as a FLU body, is at::

    R_enu_dev = R_enu_ecef(lat, lon) R_ecef_frd diag(1, -1, -1)

    R_enu_ecef = [[-sin lon,          cos lon,         0     ],
                  [-sin lat cos lon, -sin lat sin lon, cos lat],
                  [ cos lat cos lon,  cos lat sin lon, sin lat]]

The device sits on the windscreen a little turned against the car (``estimate_mount``: +0.82
deg of yaw and -3.77 deg of pitch on the example drive), and a tracker needs the car's heading,
so the Imu is the car's, in ``base_link``: ``R_enu_base = R_enu_dev M^-1`` and the angular rate
``M (w_f, -w_r, -w_d)``, with M the mount (the device's axes in the car's). Its yaw is measured
from true east (the UTM grid's east differs by the meridian convergence, +0.32 deg on the
example drive). One Imu message per gyro sample, its orientation slerped between the two poses
around it (20 Hz poses, 100 Hz gyro); a gyro sample before the first pose or after the last has
no orientation and is left out (counted). With ``--poses ublox`` the Imu carries the gyro alone,
its orientation marked absent (``orientation_covariance[0] = -1``, sensor_msgs' rule; the mount
still comes from laika's poses: it is the car's calibration, not a measurement of the drive).
No accelerometer is in the processed log: ``linear_acceleration_covariance[0] = -1``. The
covariances of what is given are all zeros ("unknown"): the dataset states none.

Vehicle bus. The wheel speed is CAN's vehicle speed [m/s] as the twist's (or VelocityReport's)
longitudinal velocity; the yaw rate beside it is the gyro's, interpolated at the CAN time (the
processed log has no yaw rate of the car's own). The driven steering is the road-wheel angle,
``steering_tire_angle = steering-wheel angle / steering ratio`` [rad] (the ratio the vehicle
file's: the shipped 2017 RAV4's, 16.88, by default), positive to the left (counter-clockwise seen
from above): the RAV4's CAN angle already has that sign (it correlates
positively with the gyro's FLU yaw rate: 0.91 over 1 s windows on the example drive).

Bad input raises ``Comma2k19Error`` naming the file: a file missing or unreadable, of the wrong
shape, a time and its values of different lengths, a time that goes back, a non-unit
quaternion, boot and GPS clocks that disagree. A sample with a non-finite value is left out and
counted in the report, never silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from hybridtrack.bags.inputs import QUATERNION_TOLERANCE
from hybridtrack.errors import HybridtrackError

VEHICLE = "toyota-rav4-2017"  # the shipped vehicle file of the car (its steering ratio; replay --vehicle)
GPS_EPOCH_UNIX = 315964800  # [s] 1980-01-06 00:00:00 UTC as Unix time
WEEK = 604800  # [s]
# GPS - UTC [s] from the given GPS time (seconds since the GPS epoch) on: the leap seconds of 2012-07-01,
# 2015-07-01 and 2017-01-01 (none since; IERS Bulletin C)
LEAP_SECONDS = ((1025136015.0, 16), (1119744016.0, 17), (1167264017.0, 18))
CLOCK_TOLERANCE = 1e-3  # [s] the boot clock's offset to UTC must hold within this over the segment
MOUNT_SPEED = 5.0  # [m/s] the device's mount is estimated from the poses at this speed or faster
MOUNT_MIN_SAMPLES = 100  # poses at least (5 s at 20 Hz), else no mount is taken out
LAIKA_SIGMA = (0.1, 0.1, 0.2)  # [m] east, north, up: the dataset's "decimetre level"
POSES = ("laika", "ublox")
STYLES = ("standard", "autoware")
GNSS_FRAME, BASE_FRAME = "gnss_link", "base_link"

# NavSatStatus / NavSatFix constants (sensor_msgs)
STATUS_FIX, STATUS_GBAS_FIX, SERVICE_GPS = 0, 2, 1
COVARIANCE_UNKNOWN, COVARIANCE_APPROXIMATED = 0, 1


@dataclass(frozen=True)
class Style:
    """Topic names and the wheel-speed type of one recording stack."""

    fix: str
    imu: str
    velocity: str
    velocity_type: str
    steering: str
    steering_type: str = "autoware_vehicle_msgs/msg/SteeringReport"


STYLE = {
    # standard ROS types wherever one exists (no standard message has a steering angle: Autoware's)
    "standard": Style(fix="/sensing/gnss/fix", imu="/sensing/imu/imu_data", velocity="/vehicle/status/twist",
                      velocity_type="geometry_msgs/msg/TwistStamped", steering="/vehicle/status/steering_status"),
    # Autoware's own vehicle interface, as an Autoware car records it
    "autoware": Style(fix="/sensing/gnss/ublox/nav_sat_fix", imu="/sensing/imu/imu_data",
                      velocity="/vehicle/status/velocity_status",
                      velocity_type="autoware_vehicle_msgs/msg/VelocityReport",
                      steering="/vehicle/status/steering_status"),
}

# file -> the shape of one sample (() a scalar; (1,) also read as a scalar)
FILES = {
    "global_pose/frame_times": (),
    "global_pose/frame_positions": (3,),
    "global_pose/frame_orientations": (4,),
    "global_pose/frame_gps_times": (2,),
    "global_pose/frame_velocities": (3,),
    "processed_log/CAN/speed/t": (),
    "processed_log/CAN/speed/value": (),
    "processed_log/CAN/steering_angle/t": (),
    "processed_log/CAN/steering_angle/value": (),
    "processed_log/IMU/gyro/t": (),
    "processed_log/IMU/gyro/value": (3,),
    "processed_log/GNSS/live_gnss_ublox/t": (),
    "processed_log/GNSS/live_gnss_ublox/value": (6,),
}
# a stream: its time file and the files of its values (one row per time)
STREAMS = {
    "poses": ("global_pose/frame_times", ("global_pose/frame_positions", "global_pose/frame_orientations",
                                          "global_pose/frame_gps_times", "global_pose/frame_velocities")),
    "speed": ("processed_log/CAN/speed/t", ("processed_log/CAN/speed/value",)),
    "steering": ("processed_log/CAN/steering_angle/t", ("processed_log/CAN/steering_angle/value",)),
    "gyro": ("processed_log/IMU/gyro/t", ("processed_log/IMU/gyro/value",)),
    "ublox": ("processed_log/GNSS/live_gnss_ublox/t", ("processed_log/GNSS/live_gnss_ublox/value",)),
}


class Comma2k19Error(HybridtrackError):
    """A comma2k19 segment folder that cannot be imported (names the file and the problem)."""


@dataclass
class Stream:
    """One stream's samples: boot-clock times [s] and one array of rows per value file."""

    t: np.ndarray
    values: tuple[np.ndarray, ...]


@dataclass(frozen=True)
class Mount:
    """The device's rotation in the car's body frame (FLU, base_link): ``v_body = rotation v_device``."""

    rotation: object  # scipy Rotation
    yaw: float  # [rad] of the device's forward axis, to the left of the car's
    pitch: float  # [rad] of the device's forward axis, up
    samples: int  # poses it was estimated from (0: not estimated, the identity)


@dataclass
class ImportReport:
    """What ``import_segment`` wrote and what it left out."""

    bag: Path
    poses: str
    style: str
    topics: dict[str, tuple[str, int]]  # topic -> (type, messages)
    skipped: dict[str, int]  # why -> samples left out
    utc_start: str  # ISO 8601, the first message
    duration_s: float
    utc_offset_s: float  # UTC - boot clock
    convergence_deg: float  # the meridian convergence at the first pose, in its UTM zone
    utm_zone: int
    ublox_latency_s: float | None  # median log time - measurement time of the u-blox fixes
    mount: Mount | None = None  # the device's mount the IMU was turned by
    vehicle: str = VEHICLE  # the car: its steering ratio made the road-wheel angles
    notes: list[str] = field(default_factory=list)


def _load(folder: Path, rel: str) -> np.ndarray:
    path = folder / rel
    if not path.is_file():
        raise Comma2k19Error(f"comma2k19 segment {folder}: {rel} is missing")
    try:
        a = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise Comma2k19Error(f"comma2k19 segment {folder}: {rel} is not a numpy array ({exc})") from exc
    if not isinstance(a, np.ndarray) or a.dtype.kind not in "fiu":
        raise Comma2k19Error(f"comma2k19 segment {folder}: {rel} is not a numeric array")
    a = a.astype(float)
    shape = FILES[rel]
    if shape == () and a.ndim == 2 and a.shape[1] == 1:
        a = a[:, 0]
    if a.ndim != 1 + len(shape) or a.shape[1:] != shape:
        want = "(N,)" if shape == () else f"(N, {shape[0]})"
        raise Comma2k19Error(f"comma2k19 segment {folder}: {rel} has shape {a.shape}, expected {want}")
    return a


def read_stream(folder: str | Path, name: str, skipped: dict[str, int]) -> Stream:
    """A stream of the segment (STREAMS), checked: every value file as long as its time file,
    times increasing; samples with a non-finite time or value left out and counted in
    ``skipped``."""
    folder = Path(folder)
    t_rel, value_rels = STREAMS[name]
    t = _load(folder, t_rel)
    values = [_load(folder, rel) for rel in value_rels]
    for rel, v in zip(value_rels, values, strict=True):
        if len(v) != len(t):
            raise Comma2k19Error(f"comma2k19 segment {folder}: {rel} has {len(v)} samples, {t_rel} {len(t)}")
    finite = np.isfinite(t)
    for v in values:
        finite &= np.all(np.isfinite(v.reshape(len(v), -1)), axis=1)
    if not finite.all():
        skipped[f"{name}: samples with a non-finite value"] = int((~finite).sum())
    t, values = t[finite], [v[finite] for v in values]
    back = np.flatnonzero(np.diff(t) <= 0.0)
    if len(back):
        k = int(back[0]) + 1
        raise Comma2k19Error(f"comma2k19 segment {folder}: {t_rel}: the time does not increase at sample {k} "
                             f"({t[k - 1]:.6f} -> {t[k]:.6f} s; {len(back)} such samples)")
    if len(t) == 0:
        raise Comma2k19Error(f"comma2k19 segment {folder}: {t_rel} has no usable samples")
    return Stream(t=t, values=tuple(values))


def gps_to_unix(week: np.ndarray, seconds: np.ndarray) -> np.ndarray:
    """GPS week and seconds of the week -> UTC as Unix time [s] (leap seconds from LEAP_SECONDS)."""
    gps = np.asarray(week, dtype=float) * WEEK + np.asarray(seconds, dtype=float)
    if np.any(gps < LEAP_SECONDS[0][0]):
        raise ValueError("GPS times before 2012-07-01 are beyond the leap-second table")
    leap = np.zeros_like(gps)
    for start, n in LEAP_SECONDS:
        leap = np.where(gps >= start, n, leap)
    return GPS_EPOCH_UNIX + gps - leap


def utc_offset(folder: Path, poses: Stream) -> float:
    """UTC - boot clock [s] from the poses' GPS times; Comma2k19Error where it does not hold within
    CLOCK_TOLERANCE over the segment."""
    gps = poses.values[2]
    try:
        offsets = gps_to_unix(gps[:, 0], gps[:, 1]) - poses.t
    except ValueError as exc:
        raise Comma2k19Error(f"comma2k19 segment {folder}: global_pose/frame_gps_times: {exc}") from exc
    offset = float(np.median(offsets))
    spread = float(np.max(np.abs(offsets - offset)))
    if spread > CLOCK_TOLERANCE:
        raise Comma2k19Error(f"comma2k19 segment {folder}: global_pose/frame_gps_times and frame_times disagree: "
                             f"UTC - boot time moves by {spread * 1e3:.1f} ms over the segment (one clock: at "
                             f"most {CLOCK_TOLERANCE * 1e3:g} ms)")
    return offset


def ecef_to_geodetic(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ECEF [m] (N, 3) -> latitude [deg], longitude [deg], height above the WGS 84 ellipsoid [m]."""
    from pyproj import Transformer

    tr = Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)
    lon, lat, h = tr.transform(xyz[:, 0], xyz[:, 1], xyz[:, 2])
    return np.asarray(lat), np.asarray(lon), np.asarray(h)


def enu_from_ecef(lat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
    """(N, 3, 3): the rotation whose rows are east, north and up at each point, in ECEF."""
    la, lo = np.radians(lat_deg), np.radians(lon_deg)
    sla, cla, slo, clo = np.sin(la), np.cos(la), np.sin(lo), np.cos(lo)
    zero = np.zeros_like(la)
    return np.stack([np.stack([-slo, clo, zero], -1),
                     np.stack([-sla * clo, -sla * slo, cla], -1),
                     np.stack([cla * clo, cla * slo, sla], -1)], axis=-2)


FRD_TO_FLU = np.diag([1.0, -1.0, -1.0])  # (forward, right, down) <-> (forward, left, up)


def enu_orientation(folder: Path, lat_deg: np.ndarray, lon_deg: np.ndarray, quat_wxyz: np.ndarray):
    """scipy Rotations R_enu_flu of the poses (module docstring); Comma2k19Error for a non-unit quaternion."""
    from scipy.spatial.transform import Rotation

    norm = np.linalg.norm(quat_wxyz, axis=1)
    bad = np.flatnonzero(np.abs(norm - 1.0) > QUATERNION_TOLERANCE)
    if len(bad):
        raise Comma2k19Error(f"comma2k19 segment {folder}: global_pose/frame_orientations: sample {bad[0]} is not a "
                             f"unit quaternion (norm {norm[bad[0]]:.6f}; {len(bad)} such samples)")
    r_ecef_frd = Rotation.from_quat(quat_wxyz[:, [1, 2, 3, 0]]).as_matrix()
    return Rotation.from_matrix(enu_from_ecef(lat_deg, lon_deg) @ r_ecef_frd @ FRD_TO_FLU)


def estimate_mount(r_enu_dev, v_enu: np.ndarray) -> Mount:
    """The device's mounting yaw and pitch on the car, from its motion, as openpilot calibrates its
    camera: the car's forward axis in the device's frame is taken as the mean direction of travel
    seen from the device, ``b = mean(R_enu_dev^T v / |v|)`` (normalised) over the poses at
    MOUNT_SPEED or faster, and ``M^-1 = Rz(atan2(b_y, b_x)) Ry(-asin(b_z))`` turns the car's axes into
    the device's. The car's axis points along its travel but for the sideslip and the device's offset
    from the rear axle (1.6 m x the curvature: under 0.1 deg at the example drive's 800 m), both
    small on a road and zero on average. Roll about the car's axis is not observable from the motion
    (it needs the accelerometer's gravity, which the processed log lacks) and is left at 0. Fewer
    than MOUNT_MIN_SAMPLES such poses: the identity (``samples`` 0)."""
    from scipy.spatial.transform import Rotation

    speed = np.linalg.norm(v_enu, axis=1)
    moving = np.hypot(v_enu[:, 0], v_enu[:, 1]) >= MOUNT_SPEED
    if moving.sum() < MOUNT_MIN_SAMPLES:
        return Mount(Rotation.identity(), 0.0, 0.0, 0)
    b = np.mean(r_enu_dev[np.flatnonzero(moving)].inv().apply(v_enu[moving] / speed[moving, None]), axis=0)
    b /= np.linalg.norm(b)
    turn, tilt = math.atan2(b[1], b[0]), math.asin(float(np.clip(b[2], -1.0, 1.0)))
    # yaw: the device's forward axis turned left of the car's; pitch: raised above it
    return Mount(Rotation.from_euler("ZY", [turn, -tilt]).inv(), -turn, -tilt, int(moving.sum()))


def _ns(t: np.ndarray) -> np.ndarray:
    return np.rint(np.asarray(t) * 1e9).astype(np.int64)


def _time(store, ns: int):
    return store.types["builtin_interfaces/msg/Time"](sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _header(store, ns: int, frame: str):
    return store.types["std_msgs/msg/Header"](stamp=_time(store, ns), frame_id=frame)


def import_segment(folder: str | Path, out: str | Path, poses: str = "laika", style: str = "standard",
                   vehicle: str | Path = VEHICLE) -> ImportReport:
    """Write the comma2k19 segment in ``folder`` as a ROS 2 bag (MCAP) at ``out`` (module docstring);
    ``vehicle`` (a shipped name or a vehicle file) gives the steering ratio."""
    from hybridtrack.bags.messages import new, typestore
    from hybridtrack.bags.recorder import BagSink
    from hybridtrack.geo import meridian_convergence, utm_zone_of
    from hybridtrack.vehicle.files import load_vehicle

    folder = Path(folder)
    car = load_vehicle(vehicle)
    steering_ratio = car.steering_ratio
    if poses not in POSES:
        raise Comma2k19Error(f"--poses must be one of {', '.join(POSES)}, got {poses!r}")
    if style not in STYLES:
        raise Comma2k19Error(f"--style must be one of {', '.join(STYLES)}, got {style!r}")
    if not folder.is_dir():
        raise Comma2k19Error(f"comma2k19 segment {folder}: no such folder")
    skipped: dict[str, int] = {}
    pose = read_stream(folder, "poses", skipped)  # the clock, always
    speed = read_stream(folder, "speed", skipped)
    steering = read_stream(folder, "steering", skipped)
    gyro = read_stream(folder, "gyro", skipped)
    ublox = read_stream(folder, "ublox", skipped) if poses == "ublox" else None
    offset = utc_offset(folder, pose)
    lat, lon, h = ecef_to_geodetic(pose.values[0])
    zone = utm_zone_of(float(lon[0]))
    gamma = meridian_convergence(float(lat[0]), float(lon[0]), zone, float(lat[0]) >= 0.0)

    store = typestore()
    st = STYLE[style]
    messages: list[tuple[int, int, str, bytes]] = []  # (log time, order, topic, CDR)
    topics: dict[str, tuple[str, int]] = {}

    def put(topic: str, msgtype: str, log_ns: int, msg) -> None:
        messages.append((int(log_ns), len(messages), topic, store.serialize_cdr(msg, msgtype)))
        kind, n = topics.get(topic, (msgtype, 0))
        topics[topic] = (kind, n + 1)

    fix_t = "sensor_msgs/msg/NavSatFix"
    latency = None
    if poses == "laika":
        var = np.diag(np.square(LAIKA_SIGMA)).ravel()
        status = new(store, "sensor_msgs/msg/NavSatStatus", status=STATUS_GBAS_FIX, service=SERVICE_GPS)
        for ns, la, lo, alt in zip(_ns(pose.t + offset), lat, lon, h, strict=True):
            put(st.fix, fix_t, ns, new(store, fix_t, header=_header(store, ns, GNSS_FRAME), status=status,
                                       latitude=float(la), longitude=float(lo), altitude=float(alt),
                                       position_covariance=var, position_covariance_type=COVARIANCE_APPROXIMATED))
    else:
        value = ublox.values[0]
        has = (np.abs(value[:, 0]) > 1e-9) | (np.abs(value[:, 1]) > 1e-9)
        out_of_range = (np.abs(value[:, 0]) > 90.0) | (np.abs(value[:, 1]) > 180.0)
        if out_of_range.any():
            k = int(np.flatnonzero(out_of_range)[0])
            raise Comma2k19Error(f"comma2k19 segment {folder}: processed_log/GNSS/live_gnss_ublox/value: sample {k} "
                                 f"is at latitude {value[k, 0]}, longitude {value[k, 1]}")
        if not has.all():
            skipped["ublox: fixes without a position (latitude and longitude 0)"] = int((~has).sum())
        measured = value[has, 3] * 1e-3  # [s] UTC, from the receiver's milliseconds
        logged = ublox.t[has] + offset
        back = np.flatnonzero(np.diff(measured) <= 0.0)
        if len(back):
            raise Comma2k19Error(f"comma2k19 segment {folder}: processed_log/GNSS/live_gnss_ublox/value: the fixes' "
                                 f"UTC time does not increase at fix {int(back[0]) + 1}")
        latency = float(np.median(logged - measured))
        status = new(store, "sensor_msgs/msg/NavSatStatus", status=STATUS_FIX, service=SERVICE_GPS)
        zeros = np.zeros(9)
        for m_ns, l_ns, row in zip(_ns(measured), _ns(logged), value[has], strict=True):
            put(st.fix, fix_t, l_ns, new(store, fix_t, header=_header(store, m_ns, GNSS_FRAME), status=status,
                                         latitude=float(row[0]), longitude=float(row[1]), altitude=float(row[4]),
                                         position_covariance=zeros, position_covariance_type=COVARIANCE_UNKNOWN))

    # the IMU in the car's body frame: the gyro in FLU turned by the device's mount, with laika's orientation
    # (less the mount) slerped to its times, or marked absent
    from scipy.spatial.transform import Slerp

    imu_t = "sensor_msgs/msg/Imu"
    r_enu_dev = enu_orientation(folder, lat, lon, pose.values[1])
    mount = estimate_mount(r_enu_dev, np.einsum("nij,nj->ni", enu_from_ecef(lat, lon), pose.values[3]))
    rate = mount.rotation.apply(gyro.values[0] * np.array([1.0, -1.0, -1.0]))
    no_accel = np.zeros(9)
    no_accel[0] = -1.0
    if poses == "laika":
        inside = (gyro.t >= pose.t[0]) & (gyro.t <= pose.t[-1])
        if not inside.all():
            skipped["gyro: samples outside the poses' time span (no orientation there)"] = int((~inside).sum())
        quats = Slerp(pose.t, r_enu_dev * mount.rotation.inv())(gyro.t[inside]).as_quat()
        orientation_cov = np.zeros(9)
    else:
        inside = np.ones(len(gyro.t), dtype=bool)
        quats = np.tile([0.0, 0.0, 0.0, 1.0], (len(gyro.t), 1))  # absent: covariance[0] = -1 says so
        orientation_cov = no_accel.copy()
    q_t = "geometry_msgs/msg/Quaternion"
    v_t = "geometry_msgs/msg/Vector3"
    for ns, q, w in zip(_ns(gyro.t[inside] + offset), quats, rate[inside], strict=True):
        put(st.imu, imu_t, ns, new(store, imu_t, header=_header(store, ns, BASE_FRAME),
                                   orientation=new(store, q_t, x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                                   w=float(q[3])),
                                   orientation_covariance=orientation_cov,
                                   angular_velocity=new(store, v_t, x=float(w[0]), y=float(w[1]), z=float(w[2])),
                                   linear_acceleration_covariance=no_accel))

    # the vehicle bus: speed (with the gyro's yaw rate at its time) and the road-wheel angle
    yaw_rate = np.interp(speed.t, gyro.t, rate[:, 2])
    for ns, v, r in zip(_ns(speed.t + offset), speed.values[0], yaw_rate, strict=True):
        if st.velocity_type.endswith("TwistStamped"):
            msg = new(store, st.velocity_type, header=_header(store, ns, BASE_FRAME),
                      twist=new(store, "geometry_msgs/msg/Twist", linear=new(store, v_t, x=float(v)),
                                angular=new(store, v_t, z=float(r))))
        else:
            msg = new(store, st.velocity_type, header=_header(store, ns, BASE_FRAME), longitudinal_velocity=float(v),
                      heading_rate=float(r))
        put(st.velocity, st.velocity_type, ns, msg)
    tire = np.radians(steering.values[0]) / steering_ratio
    for ns, a in zip(_ns(steering.t + offset), tire, strict=True):
        put(st.steering, st.steering_type, ns, new(store, st.steering_type, stamp=_time(store, ns),
                                                  steering_tire_angle=float(a)))

    messages.sort(key=lambda m: (m[0], m[1]))
    sink = BagSink(out)
    sink.open(store)
    try:
        for topic, (kind, _) in topics.items():
            sink.add(topic, kind)
        for ns, _, topic, data in messages:
            sink.write(topic, ns, data)
        for key, text in (("hybridtrack.vehicle", car.name), ("hybridtrack.source", f"comma2k19 segment {folder}"),
                          ("hybridtrack.poses", poses)):
            sink.writer.set_custom_data(key, text)
    finally:
        sink.close()
    first, last = messages[0][0], messages[-1][0]
    start = datetime.fromtimestamp(first * 1e-9, tz=UTC).isoformat(timespec="milliseconds")
    notes = [f"replay with --vehicle {vehicle} (its steering ratio {steering_ratio:g} made the road-wheel angles)"]
    if mount.samples:
        notes.append(f"the device's mount taken out of the IMU: yaw {math.degrees(mount.yaw):+.2f} deg (left), pitch "
                     f"{math.degrees(mount.pitch):+.2f} deg (up), from {mount.samples} poses at "
                     f"{MOUNT_SPEED:g} m/s or faster")
    else:
        notes.append(f"the device's mount not taken out of the IMU: fewer than {MOUNT_MIN_SAMPLES} poses at "
                     f"{MOUNT_SPEED:g} m/s or faster")
    return ImportReport(bag=Path(out), poses=poses, style=style, topics=topics, skipped=skipped, utc_start=start,
                        duration_s=(last - first) * 1e-9, utc_offset_s=offset, convergence_deg=math.degrees(gamma),
                        utm_zone=zone, ublox_latency_s=latency, mount=mount, vehicle=car.name, notes=notes)


__all__ = ["POSES", "STYLES", "Comma2k19Error", "ImportReport", "enu_orientation", "gps_to_unix", "import_segment",
           "read_stream"]

"""comma2k19 import: the shared example segment against its own poses (positions, UTC clock, the
Imu's yaw from true east, the steering's sign against the gyro), a synthetic segment of known
motion, and bad folders (a file missing, arrays of different lengths, a time going back, a
non-unit quaternion, non-finite samples counted)."""

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags", reason="ROS 2 bags need the bags extra (pip install 'hybridtrack[bags]')")

from hybridtrack.bags.comma2k19 import (  # noqa: E402
    FILES,
    VEHICLE,
    Comma2k19Error,
    enu_from_ecef,
    enu_orientation,
    gps_to_unix,
    import_segment,
)
from hybridtrack.bags.messages import seconds, typestore  # noqa: E402
from hybridtrack.geo import meridian_convergence, utm_zone_of, wgs84_to_utm  # noqa: E402
from hybridtrack.vehicle.files import load_vehicle, resolve_vehicle  # noqa: E402

RAV4 = load_vehicle(VEHICLE)

SEGMENT = (Path(__file__).resolve().parents[3] / "shared" / "data" / "comma2k19" / "Example_1"
           / "b0c9d2329ad1606b|2018-08-02--08-34-47" / "40")
needs_segment = pytest.mark.skipif(not SEGMENT.is_dir(), reason=f"the comma2k19 example segment is not at {SEGMENT}")


def _read(bag: Path) -> dict[str, list]:
    """topic -> [(log time [s], message)] of a bag."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([bag], default_typestore=typestore()) as reader:
        for conn, ts, raw in reader.messages():
            out.setdefault(conn.topic, []).append((ts * 1e-9, reader.deserialize(raw, conn.msgtype)))
    return out


def _yaw(msgs) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    q = np.array([[m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w] for _, m in msgs])
    r = Rotation.from_quat(q).as_matrix()
    return np.arctan2(r[:, 1, 0], r[:, 0, 0])  # the heading of the body's x axis, from ENU's east


def _stamps(msgs) -> np.ndarray:
    return np.array([seconds(m.header.stamp) for _, m in msgs])


def _ecef(lat, lon, h):
    from pyproj import Transformer

    tr = Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
    return np.column_stack(tr.transform(lon, lat, h))


@pytest.fixture(scope="module")
def laika(tmp_path_factory):
    if not SEGMENT.is_dir():
        pytest.skip(f"the comma2k19 example segment is not at {SEGMENT}")
    bag = tmp_path_factory.mktemp("comma") / "laika"
    report = import_segment(SEGMENT, bag)
    return report, _read(bag)


def _load(rel: str) -> np.ndarray:
    return np.load(SEGMENT / rel)


def test_gps_time_to_utc_takes_out_the_leap_seconds():
    # the example segment's first pose: GPS week 2012, 404106.397 s -> 2018-08-02 16:14:48.397 UTC (18 leap seconds)
    assert gps_to_unix(2012, 404106.397) == pytest.approx(1533226488.397, abs=1e-6)
    # 2016-12-31 23:59:59 UTC (17 leap seconds) and 2017-01-01 00:00:00 UTC (18) are one second apart
    gps_before, gps_after = 1167264016.0, 1167264018.0
    assert gps_to_unix(gps_before // 604800, gps_before % 604800) == pytest.approx(1483228799.0)
    assert gps_to_unix(gps_after // 604800, gps_after % 604800) == pytest.approx(1483228800.0)
    with pytest.raises(ValueError, match="2012"):
        gps_to_unix(1600, 0.0)


@needs_segment
def test_the_fixes_are_the_laika_poses_on_a_utc_clock(laika):
    report, msgs = laika
    fixes = msgs["/sensing/gnss/fix"]
    assert len(fixes) == 1200 == report.topics["/sensing/gnss/fix"][1]
    lat = np.array([m.latitude for _, m in fixes])
    lon = np.array([m.longitude for _, m in fixes])
    alt = np.array([m.altitude for _, m in fixes])
    # back to ECEF with pyproj: the poses' own positions, to a millimetre
    assert np.max(np.linalg.norm(_ecef(lat, lon, alt) - _load("global_pose/frame_positions"), axis=1)) < 1e-3
    # header stamp = log time = the pose's time on UTC; GPS time less 18 s
    gps = _load("global_pose/frame_gps_times")
    utc = 315964800 + gps[:, 0] * 604800 + gps[:, 1] - 18
    assert np.max(np.abs(_stamps(fixes) - utc)) < 1e-6
    assert np.max(np.abs(np.array([t for t, _ in fixes]) - utc)) < 1e-6
    assert report.utc_start.startswith("2018-08-02T16:14:48.39")
    m = fixes[0][1]
    assert m.status.status == 2 and m.position_covariance_type == 1  # GBAS, APPROXIMATED
    assert m.position_covariance[0] == pytest.approx(0.01) and m.position_covariance[8] == pytest.approx(0.04)
    # every topic's log times in order, all within the drive's minute
    everything = sorted(t for topic in msgs.values() for t, _ in topic)
    assert everything[0] >= utc[0] - 1.0 and everything[-1] <= utc[-1] + 1.0


@needs_segment
def test_the_imu_yaw_is_from_true_east_along_the_velocity(laika):
    report, msgs = laika
    imu = msgs["/sensing/imu/imu_data"]
    assert len(imu) == 6256 - report.skipped["gyro: samples outside the poses' time span (no orientation there)"]
    t_imu, yaw = _stamps(imu), _yaw(imu)
    fixes = msgs["/sensing/gnss/fix"]
    t_fix = _stamps(fixes)
    lat = np.array([m.latitude for _, m in fixes])
    lon = np.array([m.longitude for _, m in fixes])
    # the velocity's direction in ENU (true east) at each pose
    v = np.einsum("nij,nj->ni", enu_from_ecef(lat, lon), _load("global_pose/frame_velocities"))
    true_course = np.interp(t_imu, t_fix, np.unwrap(np.arctan2(v[:, 1], v[:, 0])))
    off_true = np.angle(np.exp(1j * (yaw - true_course)))
    assert abs(np.degrees(np.mean(off_true))) < 0.02  # the car's heading (the device's mount taken out)
    assert np.degrees(np.std(off_true)) < 0.2
    # the direction of the track in the UTM grid: the Imu's yaw lies the convergence below it
    zone = utm_zone_of(float(lon[0]))
    x, y = wgs84_to_utm(lat, lon, zone)
    grid_course = np.interp(t_imu, t_fix, np.unwrap(np.arctan2(np.gradient(y), np.gradient(x))))
    gamma = meridian_convergence(float(lat[0]), float(lon[0]), zone)
    assert math.degrees(gamma) == pytest.approx(0.32, abs=0.01) == report.convergence_deg
    off_grid = np.angle(np.exp(1j * (yaw - grid_course)))
    assert np.degrees(np.mean(off_grid)) == pytest.approx(-math.degrees(gamma), abs=0.02)
    # the mount: under a degree of yaw (README), the camera pitched down
    assert 0.3 < math.degrees(report.mount.yaw) < 1.0 and report.mount.pitch < 0.0


@needs_segment
def test_the_device_orientation_agrees_with_a_geodesic_azimuth():
    """Independently of the ENU matrix: a point 100 m along the device's forward axis (ECEF), its
    geodesic azimuth from true north (pyproj's Geod), against the yaw of enu_orientation."""
    from pyproj import Geod, Transformer
    from scipy.spatial.transform import Rotation

    p = _load("global_pose/frame_positions")[::100]
    q = _load("global_pose/frame_orientations")[::100]
    to_geo = Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)
    lon, lat, _ = to_geo.transform(p[:, 0], p[:, 1], p[:, 2])
    ahead = p + 100.0 * Rotation.from_quat(q[:, [1, 2, 3, 0]]).apply([1.0, 0.0, 0.0])
    lon2, lat2, _ = to_geo.transform(ahead[:, 0], ahead[:, 1], ahead[:, 2])
    azimuth, _, _ = Geod(ellps="WGS84").inv(lon, lat, lon2, lat2)
    m = enu_orientation(SEGMENT, np.asarray(lat), np.asarray(lon), q).as_matrix()
    yaw = np.degrees(np.arctan2(m[:, 1, 0], m[:, 0, 0]))
    assert np.max(np.abs((90.0 - np.asarray(azimuth)) - yaw)) < 0.01


@needs_segment
def test_the_steering_is_the_road_wheel_angle_positive_to_the_left(laika):
    _, msgs = laika
    steer = msgs["/vehicle/status/steering_status"]
    assert len(steer) == 4974
    angle = np.array([m.steering_tire_angle for _, m in steer])
    wheel = _load("processed_log/CAN/steering_angle/value")
    assert RAV4.steering_ratio == 16.88
    assert np.allclose(angle, np.radians(wheel) / RAV4.steering_ratio, atol=1e-7)  # float32
    # sign: the kinematic yaw rate of the steering rises and falls with the gyro's (FLU, z up), over 1 s means
    t_s = np.array([seconds(m.stamp) for _, m in steer])
    twist = msgs["/vehicle/status/twist"]
    speed = np.interp(t_s, _stamps(twist), [m.twist.linear.x for _, m in twist])
    imu = msgs["/sensing/imu/imu_data"]
    gyro = np.interp(t_s, _stamps(imu), [m.angular_velocity.z for _, m in imu])
    kinematic = speed * np.tan(angle) / RAV4.wheelbase
    window = np.ones(83) / 83  # CAN at 83 Hz: 1 s
    corr = np.corrcoef(np.convolve(kinematic, window, "valid"), np.convolve(gyro, window, "valid"))[0, 1]
    assert corr > 0.85


@needs_segment
def test_ublox_fixes_keep_their_measurement_time_and_the_imu_is_a_gyro(tmp_path):
    report = import_segment(SEGMENT, tmp_path / "ublox", poses="ublox", style="autoware")
    msgs = _read(tmp_path / "ublox")
    fixes = msgs["/sensing/gnss/ublox/nav_sat_fix"]
    raw = _load("processed_log/GNSS/live_gnss_ublox/value")
    assert len(fixes) == len(raw) == 579
    stamps, logged = _stamps(fixes), np.array([t for t, _ in fixes])
    assert np.allclose(stamps, raw[:, 3] * 1e-3, atol=1e-6)  # the receiver's UTC
    latency = np.median(logged - stamps)
    assert 0.15 < latency < 0.25 and report.ublox_latency_s == pytest.approx(latency, abs=1e-6)
    assert {m.status.status for _, m in fixes} == {0} and {m.position_covariance_type for _, m in fixes} == {0}
    imu = msgs["/sensing/imu/imu_data"]
    assert len(imu) == 6256 and all(m.orientation_covariance[0] == -1.0 for _, m in imu)
    assert "/vehicle/status/velocity_status" in msgs
    vel = msgs["/vehicle/status/velocity_status"]
    assert vel[0][1].__msgtype__ == "autoware_vehicle_msgs/msg/VelocityReport"
    assert vel[0][1].longitudinal_velocity == pytest.approx(_load("processed_log/CAN/speed/value")[0, 0], rel=1e-6)


# --- a synthetic segment of known motion, and bad folders ---

def _save(folder: Path, rel: str, array) -> None:
    path = folder / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:  # no extension, as the dataset's files (np.save would add .npy)
        np.save(f, np.asarray(array, dtype=float))


def _tamper(folder: Path, rel: str, index, value) -> None:
    """The array at ``rel`` with ``a[index] = value`` (``value(a)`` where it is callable), saved back."""
    a = np.load(folder / rel)
    a[index] = value(a) if callable(value) else value
    _save(folder, rel, a)


def _synthetic(folder: Path, seconds_: float = 10.0) -> Path:
    """A car driving due north at 10 m/s, level, near the example drive (37.72 N, 122.47 W),
    the device turned 1 deg to the left of the car and pitched 2 deg down."""
    from scipy.spatial.transform import Rotation

    lat0, lon0 = 37.72, -122.47
    t = 46400.0 + np.arange(0.0, seconds_, 0.05)
    lat = lat0 + 10.0 * (t - t[0]) / 111_000.0
    lon = np.full_like(t, lon0)
    h = np.full_like(t, 20.0)
    pos = _ecef(lat, lon, h)
    e2e = enu_from_ecef(lat, lon)  # rows: east, north, up in ECEF
    # the car heads north (ENU yaw +90 deg); the device: 1 deg more to the left, 2 deg nose down
    r_enu_dev = Rotation.from_euler("ZY", [math.radians(91.0), math.radians(2.0)]).as_matrix()
    r_ecef_frd = np.transpose(e2e, (0, 2, 1)) @ r_enu_dev @ np.diag([1.0, -1.0, -1.0])
    q = Rotation.from_matrix(r_ecef_frd).as_quat()[:, [3, 0, 1, 2]]
    vel = np.transpose(e2e, (0, 2, 1)) @ np.array([0.0, 10.0, 0.0])
    gps_s = 404106.0 + (t - t[0])
    _save(folder, "global_pose/frame_times", t)
    _save(folder, "global_pose/frame_positions", pos)
    _save(folder, "global_pose/frame_orientations", q)
    _save(folder, "global_pose/frame_velocities", vel)
    _save(folder, "global_pose/frame_gps_times", np.column_stack([np.full_like(t, 2012.0), gps_s]))
    tc = t[0] + np.arange(0.0, seconds_, 0.012)
    _save(folder, "processed_log/CAN/speed/t", tc)
    _save(folder, "processed_log/CAN/speed/value", np.full((len(tc), 1), 10.0))
    _save(folder, "processed_log/CAN/steering_angle/t", tc)
    _save(folder, "processed_log/CAN/steering_angle/value", np.full(len(tc), 1.688))  # 0.1 deg of road wheel
    tg = t[0] + 0.001 + np.arange(0.0, seconds_ - 0.01, 0.01)
    _save(folder, "processed_log/IMU/gyro/t", tg)
    _save(folder, "processed_log/IMU/gyro/value", np.column_stack([np.zeros(len(tg)), np.zeros(len(tg)),
                                                                  np.full(len(tg), -0.01)]))  # 0.01 rad/s left
    tu = t[::2] + 0.2
    utc_ms = (gps_to_unix(2012, gps_s[::2])) * 1e3
    _save(folder, "processed_log/GNSS/live_gnss_ublox/t", tu)
    _save(folder, "processed_log/GNSS/live_gnss_ublox/value",
          np.column_stack([lat[::2], lon[::2], np.full(len(tu), 10.0), utc_ms, h[::2], np.zeros(len(tu))]))
    return folder


def test_a_car_heading_due_north_has_an_enu_yaw_of_90_degrees(tmp_path):
    seg = _synthetic(tmp_path / "seg")
    report = import_segment(seg, tmp_path / "bag")
    msgs = _read(tmp_path / "bag")
    yaw = np.degrees(_yaw(msgs["/sensing/imu/imu_data"]))
    assert np.allclose(yaw, 90.0, atol=1e-3)  # true north, the device's 1 deg mount taken out
    assert math.degrees(report.mount.yaw) == pytest.approx(1.0, abs=1e-3)
    assert math.degrees(report.mount.pitch) == pytest.approx(-2.0, abs=1e-3)
    imu = msgs["/sensing/imu/imu_data"][0][1]
    assert imu.header.frame_id == "base_link" and imu.linear_acceleration_covariance[0] == -1.0
    assert imu.angular_velocity.z == pytest.approx(0.01 * math.cos(math.radians(2.0)), rel=1e-6)  # FLU: z up
    steer = msgs["/vehicle/status/steering_status"][0][1].steering_tire_angle
    assert steer == pytest.approx(math.radians(0.1), rel=1e-5)
    assert msgs["/vehicle/status/twist"][0][1].twist.linear.x == pytest.approx(10.0)
    assert not report.skipped or set(report.skipped) == {
        "gyro: samples outside the poses' time span (no orientation there)"}


@pytest.mark.parametrize("rel", sorted(r for r in FILES if "ublox" not in r))
def test_a_missing_file_is_named(tmp_path, rel):
    seg = _synthetic(tmp_path / "seg", 2.0)
    (seg / rel).unlink()
    with pytest.raises(Comma2k19Error, match=f"{rel} is missing"):
        import_segment(seg, tmp_path / "bag")
    assert not (tmp_path / "bag").exists()


def test_the_ublox_file_is_needed_only_for_ublox_poses(tmp_path):
    seg = _synthetic(tmp_path / "seg", 2.0)
    shutil.rmtree(seg / "processed_log/GNSS")
    import_segment(seg, tmp_path / "bag")  # laika: no u-blox needed
    with pytest.raises(Comma2k19Error, match="live_gnss_ublox/t is missing"):
        import_segment(seg, tmp_path / "bag2", poses="ublox")


def test_arrays_of_different_lengths_are_named(tmp_path):
    seg = _synthetic(tmp_path / "seg", 2.0)
    rel = "processed_log/CAN/steering_angle/value"
    _save(seg, rel, np.load(seg / rel)[:-3])
    with pytest.raises(Comma2k19Error, match=r"steering_angle/value has \d+ samples, .*steering_angle/t \d+"):
        import_segment(seg, tmp_path / "bag")
    rel = "global_pose/frame_orientations"
    seg2 = _synthetic(tmp_path / "seg2", 2.0)
    _save(seg2, rel, np.load(seg2 / rel)[:, :3])
    with pytest.raises(Comma2k19Error, match=r"frame_orientations has shape \(40, 3\), expected \(N, 4\)"):
        import_segment(seg2, tmp_path / "bag")


def test_bad_values_are_refused_or_counted(tmp_path):
    seg = _synthetic(tmp_path / "seg", 2.0)
    _tamper(seg, "processed_log/IMU/gyro/value", (5, 2), np.nan)
    report = import_segment(seg, tmp_path / "bag")
    assert report.skipped["gyro: samples with a non-finite value"] == 1
    _tamper(seg, "processed_log/CAN/speed/t", 7, lambda t: t[5])
    with pytest.raises(Comma2k19Error, match="speed/t: the time does not increase at sample 7"):
        import_segment(seg, tmp_path / "bag")
    seg = _synthetic(tmp_path / "seg2", 2.0)
    _tamper(seg, "global_pose/frame_orientations", 3, lambda q: q[3] * 1.01)
    with pytest.raises(Comma2k19Error, match="frame_orientations: sample 3 is not a unit quaternion"):
        import_segment(seg, tmp_path / "bag")
    seg = _synthetic(tmp_path / "seg3", 2.0)
    # the GPS clock jumps against the boot clock
    _tamper(seg, "global_pose/frame_gps_times", np.s_[10:, 1], lambda g: g[10:, 1] + 0.5)
    with pytest.raises(Comma2k19Error, match="frame_gps_times and frame_times disagree"):
        import_segment(seg, tmp_path / "bag")
    with pytest.raises(Comma2k19Error, match="no such folder"):
        import_segment(tmp_path / "nowhere", tmp_path / "bag")
    with pytest.raises(Comma2k19Error, match="--poses"):
        import_segment(seg, tmp_path / "bag", poses="gps")


def test_the_steering_ratio_is_the_vehicle_files(tmp_path):
    seg = _synthetic(tmp_path / "seg", 2.0)
    text = resolve_vehicle(VEHICLE).read_text(encoding="utf-8")
    assert "steering_ratio: 16.88" in text
    car = tmp_path / "half-ratio.yaml"
    car.write_text(text.replace("steering_ratio: 16.88", "steering_ratio: 8.44").replace(
        "name: toyota-rav4-2017", "name: half-ratio"), encoding="utf-8")
    report = import_segment(seg, tmp_path / "bag", vehicle=car)
    steer = _read(tmp_path / "bag")["/vehicle/status/steering_status"][0][1].steering_tire_angle
    assert steer == pytest.approx(math.radians(0.2), rel=1e-5) and report.vehicle == "half-ratio"


def test_the_cli_prints_the_topics_and_the_vehicle(tmp_path):
    from typer.testing import CliRunner

    from hybridtrack.cli.main import app

    seg = _synthetic(tmp_path / "seg", 3.0)
    res = CliRunner().invoke(app, ["import", "comma2k19", str(seg), "--out", str(tmp_path / "bag")])
    assert res.exit_code == 0, res.output
    assert "sensor_msgs/msg/NavSatFix" in res.output and "--vehicle toyota-rav4-2017" in res.output
    assert "meridian convergence +0.32" in res.output

"""Replay of a bag as another stack records it (SPEC section 13): standard types under its own topic
names, found by type; NavSatFix status and covariance as fix quality and HDOP; header stamps as
measurement times; the ENU Imu's yaw from any tilt, to the grid; a gyro-only IMU; trackers not run
for what they lack; the zero and map-curvature baselines; bad input counted or refused."""

import io
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from rich.console import Console

pytest.importorskip("rosbags", reason="ROS 2 bags need the bags extra (pip install 'hybridtrack[bags]')")

from hybridtrack.bags.inputs import enu_yaw, navsat_fix  # noqa: E402
from hybridtrack.bags.messages import new, typestore  # noqa: E402
from hybridtrack.bags.replay import BagError, replay  # noqa: E402
from hybridtrack.geo import meridian_convergence, true_to_grid_yaw, utm_to_wgs84  # noqa: E402
from hybridtrack.maps import load_scenario  # noqa: E402
from hybridtrack.observer.reliability import gps_reliable  # noqa: E402
from hybridtrack.trackers import SteeringCommand  # noqa: E402
from hybridtrack.trackers.registry import register, unregister  # noqa: E402
from hybridtrack.units import wrap_angle  # noqa: E402
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR  # noqa: E402

SPEED = 8.0  # [m/s]
START = 10.0  # [m] the rear axle's station at t = 0
T0 = 1_700_000_000  # [s] a ROS time, as a real stack stamps (replay's t = 0: its whole second)
OFFSET = math.radians(0.2)  # [rad] the synthetic driver steers this much left of the map's curvature
VELOCITY = {"twist": "geometry_msgs/msg/TwistStamped", "odometry": "nav_msgs/msg/Odometry",
            "autoware": "autoware_vehicle_msgs/msg/VelocityReport",
            "autoware_auto": "autoware_auto_vehicle_msgs/msg/VelocityReport"}
STEERING = {"autoware": "autoware_vehicle_msgs/msg/SteeringReport",
            "autoware_auto": "autoware_auto_vehicle_msgs/msg/SteeringReport"}


def _quat(yaw: float, pitch: float, roll: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the ZYX angles (yaw about z, then pitch about y, then roll about x)."""
    cy, sy, cp, sp, cr, sr = (math.cos(yaw / 2), math.sin(yaw / 2), math.cos(pitch / 2), math.sin(pitch / 2),
                              math.cos(roll / 2), math.sin(roll / 2))
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


class Drive:
    """A car on the scenario's route at constant speed, its rear axle exactly on it: the truth of
    every message at time t after T0."""

    def __init__(self, scenario: str = "steep_curve"):
        self.sc = load_scenario(scenario)
        r = self.sc.hdmap.route
        self.r, self.yaw = r, np.unwrap(r.yaw)

    def at(self, t: float):
        r, s = self.r, START + SPEED * t
        x, y, yaw = np.interp(s, r.s, r.x), np.interp(s, r.s, r.y), float(np.interp(s, r.s, self.yaw))
        return float(x), float(y), yaw, float(np.interp(s, r.s, r.kappa))

    def antenna(self, t: float) -> tuple[float, float]:
        x, y, yaw, _ = self.at(t)
        lat, lon = utm_to_wgs84(x + CAR.gnss_x * math.cos(yaw), y + CAR.gnss_x * math.sin(yaw), self.sc.utm_zone)
        return float(lat), float(lon)

    def true_yaw(self, t: float) -> float:
        lat, lon = self.antenna(t)
        return self.at(t)[2] - meridian_convergence(lat, lon, self.sc.utm_zone)

    def driven(self, t: float) -> float:
        return math.atan(CAR.wheelbase * self.at(t)[3]) + OFFSET


def hdr(st, t: float, frame: str):
    """A header stamped t after T0, exactly to the nanosecond."""
    ns = T0 * 10**9 + round(t * 1e9)
    return new(st, "std_msgs/msg/Header", frame_id=frame,
               stamp=new(st, "builtin_interfaces/msg/Time", sec=ns // 10**9, nanosec=ns % 10**9))


def write_bag(path, drive: Drive, duration: float = 8.0, *, wheel: str = "autoware",
              steering: str | None = "autoware", fixes: tuple[str, ...] = ("/sensing/gnss/fix",), status: int = 2,
              cov_type: int = 0, sigma: float = 0.02, fix_lag: float = 0.0, gyro_only: bool = False,
              tilt: tuple[float, float] = (0.1, 0.03), bad_quaternion_at: float | None = None,
              all_nan_quaternions: bool = False, nan_fix_at: float | None = None, no_fix_at: float | None = None,
              back_fix_at: float | None = None):
    """A bag in standard types under another stack's names: NavSatFix (10 Hz), ENU Imu (100 Hz),
    a wheel speed (50 Hz), Autoware's SteeringReport (50 Hz), no camera. Stamps are header stamps;
    a fix is logged ``fix_lag`` after it was measured."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    st = typestore()
    msgs = []  # (log time [s], topic, type, message)

    def vec(x=0.0, y=0.0, z=0.0):
        return new(st, "geometry_msgs/msg/Vector3", x=x, y=y, z=z)

    for k in range(round(duration * 10)):
        t = k * 0.1
        stamp = t
        if back_fix_at is not None and abs(t - back_fix_at) < 1e-9:
            stamp = t - 0.35  # a stamp behind its predecessor's
        lat, lon = drive.antenna(stamp)
        fix_status = -1 if no_fix_at is not None and abs(t - no_fix_at) < 1e-9 else status
        if nan_fix_at is not None and abs(t - nan_fix_at) < 1e-9:
            lat = lon = math.nan
        cov = np.zeros(9)
        cov[0] = cov[4] = sigma**2
        cov[8] = (2 * sigma) ** 2
        for topic in fixes:
            msgs.append((t + fix_lag, topic, "sensor_msgs/msg/NavSatFix", new(
                st, "sensor_msgs/msg/NavSatFix", header=hdr(st, stamp, "gnss"),
                status=new(st, "sensor_msgs/msg/NavSatStatus", status=fix_status, service=1), latitude=lat,
                longitude=lon, altitude=40.0, position_covariance=cov, position_covariance_type=cov_type)))
    for k in range(round(duration * 100)):
        t = k * 0.01
        x, y, z, w = _quat(drive.true_yaw(t), *tilt)
        if all_nan_quaternions or (bad_quaternion_at is not None and abs(t - bad_quaternion_at) < 1e-9):
            x = y = z = w = math.nan
        ocov = np.zeros(9)
        if gyro_only:
            x, y, z, w = 0.0, 0.0, 0.0, 1.0  # (a driver's default; the covariance says it is no orientation)
            ocov[0] = -1.0
        msgs.append((t, "/sensing/imu/imu_data", "sensor_msgs/msg/Imu", new(
            st, "sensor_msgs/msg/Imu", header=hdr(st, t, "imu_link"),
            orientation=new(st, "geometry_msgs/msg/Quaternion", x=x, y=y, z=z, w=w), orientation_covariance=ocov,
            angular_velocity=vec(z=SPEED * drive.at(t)[3]))))
    for k in range(round(duration * 50)):
        t = k * 0.02
        kind = VELOCITY[wheel]
        if wheel == "twist":
            msg = new(st, kind, header=hdr(st, t, "base_link"),
                      twist=new(st, "geometry_msgs/msg/Twist", linear=vec(SPEED)))
        elif wheel == "odometry":
            twist = new(st, "geometry_msgs/msg/Twist", linear=vec(SPEED))
            msg = new(st, kind, header=hdr(st, t, "odom"),
                      twist=new(st, "geometry_msgs/msg/TwistWithCovariance", twist=twist))
        else:
            msg = new(st, kind, header=hdr(st, t, "base_link"), longitudinal_velocity=SPEED)
        msgs.append((t, "/vehicle/status/velocity_status", kind, msg))
        if steering is not None:
            msgs.append((t, "/vehicle/status/steering_status", STEERING[steering], new(
                st, STEERING[steering], stamp=hdr(st, t, "").stamp, steering_tire_angle=drive.driven(t))))
    msgs.sort(key=lambda m: m[0])
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {}
        for _, topic, kind, _ in msgs:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, kind, typestore=st)
        for t, topic, kind, msg in msgs:
            writer.write(conns[topic], T0 * 10**9 + round(t * 1e9), st.serialize_cdr(msg, kind))
    return path


SEEN: dict[str, list] = {}


class Probe:
    """A tracker that steers straight and keeps every observation it was given."""

    rate_hz = 50.0

    def __init__(self, name, needs):
        self.name, self.needs = name, frozenset(needs)
        SEEN[name] = []

    def reset(self, steer=0.0):
        pass

    def command(self, obs):
        SEEN[self.name].append(obs)
        return SteeringCommand(0.0, source=self.name)


@pytest.fixture
def probes():
    register("probe-gnss")(lambda vehicle, hdmap: Probe("probe-gnss", {"gnss"}))
    register("probe-imu")(lambda vehicle, hdmap: Probe("probe-imu", {"gnss", "imu"}))
    yield SEEN
    unregister("probe-gnss")
    unregister("probe-imu")


@pytest.fixture(scope="module")
def drive():
    return Drive()


def test_another_stacks_bag_replays_without_topic_options(tmp_path, drive):
    """Each input found by its type; wheel speed from TwistStamped, Odometry and VelocityReport
    (both packages) and SteeringReport of both packages give the same commands."""
    out = {}
    for wheel, steering in (("autoware", "autoware"), ("autoware_auto", "autoware_auto"), ("twist", "autoware"),
                            ("odometry", "autoware_auto")):
        bag = write_bag(tmp_path / wheel, drive, wheel=wheel, steering=steering)
        out[wheel] = res = replay(bag, ["pp-gps", "stanley-gps"], scenario="steep_curve")
        assert res.inputs == {"wheel": "/vehicle/status/velocity_status (type)",
                              "steering": "/vehicle/status/steering_status (type)",
                              "fix": "/sensing/gnss/fix (type)", "imu": "/sensing/imu/imu_data (type)"}
        assert res.ticks == 400 and not res.not_run and not res.errors
        assert res.as_dict()["vehicle"] == "ioniq-electric-2020"  # (the default: no --vehicle)
        for name in ("pp-gps", "stanley-gps"):
            steer = np.asarray(res.traces[name].steer)
            assert np.isfinite(steer[5:]).all()  # a command on every cycle once the first fix is in
            assert res.as_dict()["trackers"][name]["command_share"] > 0.97
            assert res.rmse_steer_deg(name) < 1.0  # (it drives the road the driver drives)
    for wheel in ("autoware_auto", "twist", "odometry"):
        for name in ("pp-gps", "stanley-gps"):
            assert np.array_equal(out[wheel].traces[name].steer, out["autoware"].traces[name].steer,
                                  equal_nan=True), (wheel, name)


def test_two_topics_of_a_type_are_an_error_listing_them_until_one_is_chosen(tmp_path, drive):
    bag = write_bag(tmp_path / "two", drive, duration=2.0, fixes=("/sensing/gnss/fix", "/sensing/gnss/ublox/fix"))
    with pytest.raises(BagError, match=r"2 topics could be fix \(sensor_msgs/msg/NavSatFix\): /sensing/gnss/fix, "
                                       r"/sensing/gnss/ublox/fix; choose one with --topic fix=NAME"):
        replay(bag, ["pp-gps"], scenario="steep_curve")
    res = replay(bag, ["pp-gps"], scenario="steep_curve", choose={"fix": "/sensing/gnss/ublox/fix"})
    assert res.inputs["fix"] == "/sensing/gnss/ublox/fix (--topic)"
    with pytest.raises(BagError, match="--topic fix=/nope: bag .* has no such topic"):
        replay(bag, ["pp-gps"], scenario="steep_curve", choose={"fix": "/nope"})
    with pytest.raises(BagError, match=r"/vehicle/status/velocity_status \(fix\) is autoware_vehicle_msgs/msg/"
                                       r"VelocityReport, not sensor_msgs/msg/NavSatFix"):
        replay(bag, ["pp-gps"], scenario="steep_curve", choose={"fix": "/vehicle/status/velocity_status"})


def test_the_yaw_of_a_tilted_quaternion_and_its_grid_yaw(tmp_path, drive, probes):
    rng = np.random.default_rng(4)
    for _ in range(200):
        yaw, pitch, roll = rng.uniform(-math.pi, math.pi), rng.uniform(-1.2, 1.2), rng.uniform(-math.pi, math.pi)
        x, y, z, w = _quat(yaw, pitch, roll)
        assert enu_yaw(SimpleNamespace(x=x, y=y, z=z, w=w)) == pytest.approx(yaw, abs=1e-9)
    x, y, z, w = _quat(0.3, math.radians(6.0), math.radians(2.0))  # a 6 deg slope and 2 deg of roll
    assert abs(2 * math.atan2(z, w) - 0.3) > math.radians(0.05)  # what the half-angle formula would have read
    assert enu_yaw(SimpleNamespace(x=2 * x, y=2 * y, z=2 * z, w=2 * w)) is None  # not a unit quaternion
    bag = write_bag(tmp_path / "tilted", drive, duration=3.0, tilt=(math.radians(6.0), math.radians(2.0)))
    replay(bag, ["probe-imu"], scenario="steep_curve")
    seen = [o for o in probes["probe-imu"] if o.imu is not None and o.gnss is not None]
    assert len(seen) > 100
    for obs in seen:  # the grid yaw of the sample, with the convergence at the latest fix
        t = obs.imu.stamp
        gamma = meridian_convergence(obs.gnss.lat, obs.gnss.lon, 52)
        # the route's grid yaw there: the ENU yaw turned by the convergence (-0.32 deg; taken at the latest fix,
        # which moves it 1e-7 rad a metre)
        assert gamma < math.radians(-0.3)
        assert wrap_angle(obs.imu.yaw - true_to_grid_yaw(drive.true_yaw(t), gamma)) == pytest.approx(0.0, abs=1e-6)
        assert wrap_angle(obs.imu.yaw - drive.at(t)[2]) == pytest.approx(0.0, abs=1e-6)


def test_header_stamps_are_the_measurement_times(tmp_path, drive, probes):
    """A fix logged 0.2 s after its header stamp: the trackers get it when it was logged, stamped when
    it was measured, at its position then; every control instant is its wheel speed's stamp."""
    bag = write_bag(tmp_path / "late", drive, duration=3.0, fix_lag=0.2)
    res = replay(bag, ["probe-imu", "pp-gps"], scenario="steep_curve")
    seen = [o for o in probes["probe-imu"] if o.gnss is not None]
    assert seen and all(o.t - o.gnss.stamp >= 0.2 - 1e-6 for o in seen)  # logged 0.2 s late: 0.2 s old or more
    for obs in seen:
        lat, lon = drive.antenna(obs.gnss.stamp)
        assert (obs.gnss.lat, obs.gnss.lon) == pytest.approx((lat, lon), abs=1e-9)  # (0.1 mm)
        assert obs.gnss.stamp == pytest.approx(round(obs.gnss.stamp, 1), abs=1e-12)  # a header stamp, 10 Hz
    assert res.time_origin_ns == T0 * 10**9 and res.tick_t[0] == 0.0
    assert np.allclose(np.diff(res.tick_t), 0.02, rtol=0.0, atol=1e-12)  # the nanoseconds kept
    lag_free = replay(write_bag(tmp_path / "prompt", drive, duration=3.0), ["pp-gps"], scenario="steep_curve")
    late, prompt = np.asarray(res.traces["pp-gps"].steer), np.asarray(lag_free.traces["pp-gps"].steer)
    ok = np.isfinite(late) & np.isfinite(prompt)
    assert ok.sum() >= 27  # (10 Hz) the latency carried forward: the late fixes steer as the prompt ones
    # 2e-6 deg; the fix taken as measured when logged, 1.6 m behind, puts pp-gps 0.025 deg off
    assert np.degrees(np.sqrt(np.mean((late[ok] - prompt[ok]) ** 2))) < 0.005


def test_navsatfix_status_and_covariance_to_fix_quality_and_hdop():
    def msg(status=2, cov_type=2, sigma=0.02, lat=37.4, lon=-122.1, var_n=None):
        cov = np.zeros(9)
        cov[0], cov[4] = sigma**2, sigma**2 if var_n is None else var_n
        return SimpleNamespace(status=SimpleNamespace(status=status), latitude=lat, longitude=lon,
                               position_covariance=cov, position_covariance_type=cov_type)

    def q(m):
        fix, problem = navsat_fix(m, 12.0, 10)
        return fix.quality, round(fix.hdop, 4), fix.has_position, problem

    assert q(msg(sigma=0.02)) == (4, round(0.02 / 1.5, 4), True, None)  # RTK: a GBAS fix of centimetres
    assert gps_reliable(navsat_fix(msg(sigma=0.02), 12.0, 10)[0])  # reliable for the observer (Table 2)
    assert q(msg(sigma=0.10))[0] == 4 and q(msg(sigma=0.11))[0] == 5  # beyond a decimetre: RTK float
    assert q(msg(sigma=0.3, var_n=0.0))[1] == round(math.sqrt(0.09 / 2) / 1.5, 4)  # sigma_h: RMS of east and north
    unknown = navsat_fix(msg(cov_type=0, sigma=0.0), 12.0, 10)[0]
    assert (unknown.quality, unknown.hdop) == (4, 1.0) and gps_reliable(unknown)  # claims no HDOP: status speaks
    assert q(msg(status=0, sigma=3.0)) == (1, 2.0, True, None)  # the recorder's (1.5 m x HDOP)^2 gives HDOP back
    assert q(msg(status=1, sigma=1.5))[:2] == (2, 1.0)
    assert q(msg(status=0, cov_type=0))[:2] == (1, 1.0) and not gps_reliable(navsat_fix(msg(status=0), 0.0, 10)[0])
    assert q(msg(status=-1)) == (0, 99.9, False, "NavSatFix NO_FIX")
    assert q(msg(lat=math.nan)) == (0, 99.9, False, "NavSatFix position not finite")
    assert q(msg(status=5)) == (0, 99.9, False, "NavSatFix status not NavSatStatus's")
    assert q(msg(sigma=math.nan)) == (5, 99.9, True, "NavSatFix covariance not finite or negative")
    assert q(msg(var_n=-1.0))[::3] == (5, "NavSatFix covariance not finite or negative")


def test_a_gyro_only_imu_is_never_read_as_yaw_zero(tmp_path, drive, probes):
    """No orientation (orientation_covariance[0] = -1): the trackers needing a yaw are not run, with
    the reason; the others run; with none left to run, a BagError says why."""
    bag = write_bag(tmp_path / "gyro", drive, duration=2.0, gyro_only=True)
    res = replay(bag, ["pp-gps", "probe-gnss", "probe-imu"], scenario="steep_curve")
    assert sorted(res.not_run) == ["pp-gps", "probe-imu"] and list(res.traces) == ["probe-gnss"]
    assert "gyro-only (orientation_covariance[0] = -1): no absolute yaw" in res.not_run["pp-gps"]
    assert all(o.imu is None for o in probes["probe-gnss"])  # (it needs none, and none is made: never a yaw of 0)
    assert res.as_dict()["not_run"]["probe-imu"] == res.not_run["probe-imu"]
    with pytest.raises(BagError, match=r"lacks an IMU yaw \(/sensing/imu/imu_data is gyro-only .*\) \(needed by "
                                       r"pp-gps, stanley-gps\)"):
        replay(bag, ["pp-gps", "stanley-gps"], scenario="steep_curve")


def test_a_tracker_without_its_camera_is_not_run_and_hybrid_runs_with_no_lanes(tmp_path, drive):
    bag = write_bag(tmp_path / "nocam", drive, duration=4.0)
    res = replay(bag, ["pp-vision", "pp-gps", "hybrid"], scenario="steep_curve")
    assert list(res.not_run) == ["pp-vision"] and "lacks /camera/lane_labels/compressed" in res.not_run["pp-vision"]
    assert sorted(res.traces) == ["hybrid", "pp-gps"] and "no camera" in res.notes["hybrid"]
    hybrid = np.asarray(res.traces["hybrid"].steer)
    assert np.isfinite(hybrid[5:]).all()  # RTK fixes (GBAS, centimetres): GPS reliable, Table 3's GPS rows steer
    assert set(res.traces["hybrid"].source[5:]) <= {"pp-gps", "stanley-gps"}
    assert all(lane is False for _, _, _, lane in res.traces["hybrid"].choice)  # no lanes
    with pytest.raises(BagError, match=r"lacks /camera/lane_labels/compressed \(needed by pp-vision\); its topics: "):
        replay(bag, ["pp-vision"], scenario="steep_curve")
    from hybridtrack.cli.tables import replay_table

    console = Console(width=400, file=io.StringIO())
    console.print(replay_table(res))
    lines = console.file.getvalue().splitlines()
    assert "| mean command - driven [deg] | zero steering RMSE [deg] | map curvature RMSE [deg] |" in "".join(
        lines[:4]).replace("┃", "|").replace("  ", " ").replace("  ", " ").replace("  ", " ")
    assert next(line for line in lines if "pp-vision" in line).rstrip(" │").endswith(
        "not run: lacks /camera/lane_labels/compressed")  # its row, with why


def test_the_zero_and_curvature_baselines_on_the_same_cycles(tmp_path, drive):
    """The driver steers the map's curvature plus 0.2 deg: the curvature baseline is 0.2 deg off
    (mean -0.2), zero steering off by the driven steering's RMS, on the tracker's cycles."""
    bag = write_bag(tmp_path / "baselines", drive, duration=8.0)
    res = replay(bag, ["pp-gps", "stanley-gps"], scenario="steep_curve")
    for name in ("pp-gps", "stanley-gps"):
        tr = res.traces[name]
        steer = np.asarray(tr.steer)
        ok = np.isfinite(steer)
        driven = np.array([drive.driven(t) for t in np.asarray(tr.t)[ok]])
        cmp = res.comparison(name)
        assert cmp["cycles"] == ok.sum() >= 79  # (10 Hz over 8 s)
        assert cmp["rmse_steer_vs_driven_deg"] == pytest.approx(np.degrees(np.sqrt(np.mean((steer[ok] - driven) ** 2))),
                                                                abs=1e-5)  # (float32 steering angles)
        assert cmp["mean_command_minus_driven_deg"] == pytest.approx(np.degrees(np.mean(steer[ok] - driven)), abs=1e-5)
        zero = cmp["baselines"]["zero"]
        assert zero["rmse_steer_vs_driven_deg"] == pytest.approx(np.degrees(np.sqrt(np.mean(driven**2))), abs=1e-5)
        assert zero["mean_command_minus_driven_deg"] == pytest.approx(-np.degrees(np.mean(driven)), abs=1e-5)
        curv = cmp["baselines"]["curvature"]
        assert curv["cycles"] == cmp["cycles"]
        # the map's curvature at the rear axle: the driver less his 0.2 deg, but where the curvature steps (the
        # curve's ends, one route sample of 0.1 m at 8 m/s a cycle) the station found may be a sample off
        assert curv["mean_command_minus_driven_deg"] == pytest.approx(-0.2, abs=0.01)
        assert curv["rmse_steer_vs_driven_deg"] == pytest.approx(0.2, abs=0.05)
    data = res.as_dict()["trackers"]["stanley-gps"]
    assert data["baselines"]["curvature"]["rmse_steer_vs_driven_deg"] == curv["rmse_steer_vs_driven_deg"]
    assert set(data) >= {"command_share", "mean_command_minus_driven_deg", "baselines", "rmse_steer_vs_driven_deg"}
    assert data["empty_because"] is None and res.empty_because("pp-gps") is None


def test_without_a_driven_steering_the_table_says_why(tmp_path, drive):
    from typer.testing import CliRunner

    from hybridtrack.cli.main import app

    bag = write_bag(tmp_path / "nodriver", drive, duration=2.0, steering=None)
    res = replay(bag, ["pp-gps"], scenario="steep_curve")
    assert res.comparison("pp-gps") is None and "no driven steering" in res.empty_because("pp-gps")
    out = CliRunner().invoke(app, ["replay", str(bag), "--scenario", "steep_curve", "--tracker", "pp-gps",
                                   "--tracker", "pp-vision", "--json", str(tmp_path / "r.json")],
                             env={"COLUMNS": "300"})
    assert out.exit_code == 0, out.output
    assert "the bag has no driven steering" in out.output and "not run: lacks" in out.output
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["driven_steering"] is False and "no driven steering" in data["trackers"]["pp-gps"]["empty_because"]
    out = CliRunner().invoke(app, ["replay", str(bag), "--scenario", "steep_curve", "--tracker", "pp-gps", "--topic",
                                   "fix=/sensing/gnss/fix"], env={"COLUMNS": "300"})
    assert out.exit_code == 0, out.output


def test_bad_samples_are_counted_and_not_used(tmp_path, drive, probes):
    """A NaN quaternion, a NaN fix, a NO_FIX and a fix stamped behind its predecessor: each counted,
    none used as a measurement."""
    bag = write_bag(tmp_path / "bad", drive, duration=3.0, bad_quaternion_at=1.0, nan_fix_at=1.5, no_fix_at=2.0,
                    back_fix_at=2.5)
    res = replay(bag, ["probe-imu"], scenario="steep_curve")
    c = res.counts
    assert (c["imu orientations not a unit quaternion"], c["NavSatFix position not finite"], c["NavSatFix NO_FIX"],
            c["out of order on /sensing/gnss/fix"]) == (1, 1, 1, 1)
    seen = probes["probe-imu"]
    assert all(math.isfinite(o.imu.yaw) for o in seen if o.imu is not None)
    assert not any(o.imu is not None and abs(o.imu.stamp - 1.0) < 1e-6 for o in seen)  # the bad sample
    at = {round(o.t, 2): o.gnss for o in seen}
    assert not at[1.5].has_position and not at[2.0].has_position  # no position then: not the last good one
    assert at[1.6].has_position
    stamps = [o.gnss.stamp for o in seen if o.gnss is not None]
    assert np.all(np.diff(stamps) >= 0) and not any(abs(s - 2.15) < 1e-6 for s in stamps)  # the stamp going back
    with pytest.raises(BagError, match=r"IMU topic /sensing/imu/imu_data: none of its 300 orientations is a unit "
                                       r"quaternion"):
        replay(write_bag(tmp_path / "nan", drive, duration=3.0, all_nan_quaternions=True), ["pp-gps"],
               scenario="steep_curve")


def test_the_vehicle_is_the_bags_unless_given():
    from hybridtrack.bags.replay import vehicle_of
    from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

    assert vehicle_of({}, None) == (IONIQ_ELECTRIC_2020, None)
    car, note = vehicle_of({"vehicle": "toyota-rav4-2017"}, None)
    assert car.name == "toyota-rav4-2017" and note is None
    car, note = vehicle_of({"vehicle": "toyota-rav4-2017"}, IONIQ_ELECTRIC_2020)
    assert car is IONIQ_ELECTRIC_2020 and "recorded with toyota-rav4-2017" in note
    with pytest.raises(BagError, match="not shipped.*--vehicle FILE"):
        vehicle_of({"vehicle": "my-own-car"}, None)


def test_header_stamps_on_another_clock_are_refused(tmp_path, drive):
    """A topic whose header stamps are far from its log times (a stamp left at 0, a device's boot
    clock) cannot give measurement times: an error naming the topic, not a drive on a wrong clock."""
    bag = write_bag(tmp_path / "clock", drive, duration=2.0, fix_lag=20.0)
    with pytest.raises(BagError, match=r"/sensing/gnss/fix's header stamps are on another clock"):
        replay(bag, ["pp-gps"], scenario="steep_curve")

"""True north and grid north (SPEC section 13), checked by geometry: the grid yaw of a motion due
north along a meridian, the simulated receiver's true course, dead reckoning reading it back, and the
recorder's ENU orientation."""

import math

import numpy as np
import pytest

from hybridtrack.geo import (
    ConvergenceGrid,
    course_to_grid_yaw,
    grid_yaw_to_course,
    meridian_convergence,
    meridian_convergence_utm,
    utm_to_wgs84,
    wgs84_to_utm,
)
from hybridtrack.maps.scenario import GnssZone, build_scenario
from hybridtrack.sensors.gnss import GnssConfig, SimulatedGnss, sim_time_of
from hybridtrack.sensors.imu import ImuSample
from hybridtrack.sensors.nmea import NmeaReader
from hybridtrack.trackers.base import Observation
from hybridtrack.trackers.localization import DeadReckoning, DeadReckoningParams
from hybridtrack.units import wrap_angle
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020 as V

# (name, lat, lon, zone, north, gamma [deg] within 0.01 deg: about dlambda sin(lat), dlambda from the central meridian)
SITES = [
    ("DGIST campus", 35.70, 128.45, 52, True, -0.32),  # 0.55 deg west of zone 52's meridian (129 E)
    ("Bergen, a zone edge", 60.39, 5.32, 32, True, -3.20),  # zone 32V (Norway's exception), 3.7 deg west of 9 E
    ("Sydney, southern", -33.87, 151.21, 56, False, 1.00),  # 1.79 deg west of 153 E in the south: gamma > 0
]
IDS = [s[0] for s in SITES]


@pytest.mark.parametrize(("name", "lat", "lon", "zone", "north", "gamma_deg"), SITES, ids=IDS)
def test_a_motion_due_north_along_a_meridian_has_the_grid_yaw_of_course_zero(name, lat, lon, zone, north, gamma_deg):
    gamma = meridian_convergence(lat, lon, zone, north)
    assert math.degrees(gamma) == pytest.approx(gamma_deg, abs=0.01)
    d = 1e-5  # [deg] of latitude, about 1.1 m each side: a central difference along the meridian
    x0, y0 = wgs84_to_utm(lat - d, lon, zone, north)
    x1, y1 = wgs84_to_utm(lat + d, lon, zone, north)
    north_yaw = math.atan2(y1 - y0, x1 - x0)
    assert abs(wrap_angle(north_yaw - course_to_grid_yaw(0.0, gamma))) < 1e-6
    assert abs(wrap_angle(north_yaw - math.pi / 2)) > 0.9 * abs(gamma)  # grid north is not true north here
    # the other way: a grid yaw of that motion written as a course is 0 (due north), not -gamma
    assert min(grid_yaw_to_course(north_yaw, gamma), 360.0 - grid_yaw_to_course(north_yaw, gamma)) < 1e-4
    # due east along the parallel (its tangent is true east): course 90 deg
    e = d / math.cos(math.radians(lat))
    x0, y0 = wgs84_to_utm(lat, lon - e, zone, north)
    x1, y1 = wgs84_to_utm(lat, lon + e, zone, north)
    assert abs(wrap_angle(math.atan2(y1 - y0, x1 - x0) - course_to_grid_yaw(90.0, gamma))) < 1e-6


@pytest.mark.parametrize(("name", "lat", "lon", "zone", "north", "gamma_deg"), SITES, ids=IDS)
def test_the_convergence_grid_is_pyprojs_within_1e_8_rad_whatever_the_order(name, lat, lon, zone, north, gamma_deg):
    x0, y0 = wgs84_to_utm(lat, lon, zone, north)
    points = np.column_stack([x0, y0]) + np.random.default_rng(0).uniform(-8000.0, 8000.0, (60, 2))
    grid = ConvergenceGrid(zone, north)
    values = [grid(x, y) for x, y in points]
    exact = [meridian_convergence_utm(x, y, zone, north) for x, y in points]
    assert np.max(np.abs(np.subtract(values, exact))) < 1e-8
    backwards = ConvergenceGrid(zone, north)
    assert [backwards(x, y) for x, y in points[::-1]][::-1] == values  # a function of the point alone


def test_the_convergence_grid_refuses_what_is_not_a_zone_or_a_point():
    for zone in (0, 61, 52.5, True):
        with pytest.raises(ValueError, match="UTM zone"):
            ConvergenceGrid(zone)
    with pytest.raises(ValueError, match="cell"):
        ConvergenceGrid(52, cell_m=0.0)
    with pytest.raises(ValueError, match="finite"):
        ConvergenceGrid(52)(math.nan, 4e6)


def _rmc_course(receiver, t, x, y, yaw, velocity=None):
    reader, fix = NmeaReader(), None
    for line in receiver.measure(t, x, y, 10.0, yaw, None, velocity=velocity):
        fix = reader.feed(line) or fix
    return reader.with_rmc(fix).course


@pytest.mark.parametrize(("name", "lat", "lon", "zone", "north", "gamma_deg"), SITES[:2], ids=IDS[:2])
def test_the_simulated_receiver_writes_a_true_course_for_a_car_driving_grid_north(name, lat, lon, zone, north,
                                                                                 gamma_deg):
    """The course written is the geodesic azimuth of a motion along the grid's y axis: gamma
    (359.68 deg at the DGIST campus, where true north leans 0.32 deg towards grid east), not 0."""
    from pyproj import Geod

    x, y = wgs84_to_utm(lat, lon, zone)
    (la0, lo0), (la1, lo1) = utm_to_wgs84(x, y - 1.0, zone), utm_to_wgs84(x, y + 1.0, zone)
    expected = Geod(ellps="WGS84").inv(lo0, la0, lo1, la1)[0] % 360.0  # the true course of driving grid north
    assert expected == pytest.approx(math.degrees(meridian_convergence(lat, lon, zone)) % 360.0, abs=1e-5)
    body = SimulatedGnss(GnssConfig(), np.random.default_rng(1), zone)  # RMC from the body's yaw
    assert _rmc_course(body, 0.0, x, y, math.pi / 2) == pytest.approx(expected, abs=0.006)  # written to 0.01 deg
    doppler = SimulatedGnss(GnssConfig(velocity_sigma=0.0), np.random.default_rng(1), zone, np.random.default_rng(2))
    course = _rmc_course(doppler, 0.0, x, y, 0.3, velocity=(0.0, 10.0))  # the velocity's direction, not the yaw
    assert course == pytest.approx(expected, abs=0.006)
    assert min(course, 360.0 - course) > 0.3  # the grid's north is not the receiver's


@pytest.mark.parametrize("imu_bias", [0.0, 0.01])
def test_dead_reckoning_reads_the_receivers_true_course_back_as_grid_north(tmp_path, imu_bias):
    """A car driving grid north at a zone's edge (Bergen, gamma -3.2 deg) without RTK: the receiver's
    Doppler course, through the NMEA text, is the only measurement of the IMU's bias, and the filter
    learns the bias the IMU has (0, or 0.01 rad), not the convergence (0.056 rad)."""
    sc = build_scenario({"name": "north", "origin": {"lat": 60.39, "lon": 5.32, "heading_deg": 90.0, "utm_zone": 32},
                         "lanes": {"width": 3.5, "same_direction": 1, "opposing": 1, "ego": 1},
                         "road": [{"type": "straight", "length": 400}], "speed": [{"from": 0, "kmh": 36}]})
    r = sc.hdmap.route
    x0, y0, yaw = float(r.x[0]), float(r.y[0]), float(r.yaw[0])
    assert yaw == pytest.approx(math.pi / 2)
    assert abs(meridian_convergence_utm(x0, y0, 32)) > math.radians(3.0)
    dr = DeadReckoning(sc.hdmap, V.gnss_x, sc.utm_zone, V.rear_slip_gain, params=DeadReckoningParams(
        doppler_course=True))
    receiver = SimulatedGnss(GnssConfig(velocity_sigma=0.0), np.random.default_rng(3), 32, np.random.default_rng(4))
    degraded = GnssZone(start=0.0, end=1e9, quality=1, hdop=1.5, drift=0.0)
    reader, fix, v, dt = NmeaReader(), None, 10.0, 0.01
    for k in range(1500):  # 15 s: an RTK fix to start from, then single fixes with their Doppler course
        t = k * dt
        x, y = x0, y0 + v * t
        if k % 10 == 0:
            for line in receiver.measure(t, x, y + V.gnss_x, v, yaw, None if k == 0 else degraded, velocity=(0.0, v)):
                fix = reader.feed(line) or fix
            fix = reader.with_rmc(fix)
            fix = type(fix)(**{**fix.__dict__, "stamp": sim_time_of(fix), "utm": wgs84_to_utm(fix.lat, fix.lon, 32)})
        obs = Observation(t=t, speed=v, gnss=fix, imu=ImuSample(stamp=t, yaw=yaw + imu_bias, yaw_rate=0.0))
        dr.update(obs, k < 10, False)
    assert dr.source == "dead reckoning" and fix.quality == 1 and fix.course is not None
    assert dr.z[2] == pytest.approx(imu_bias, abs=3e-4)  # the course's 0.01 deg is 1.7e-4 rad


def test_the_recorders_imu_orientation_is_enu_and_its_rpy_the_grid(tmp_path):
    pytest.importorskip("rosbags", reason="ROS 2 bags need the bags extra (pip install 'hybridtrack[bags]')")
    from rosbags.highlevel import AnyReader

    from hybridtrack.bags.messages import TOPICS
    from hybridtrack.bags.recorder import BagSink, MessageRecorder
    from hybridtrack.sim import simulate

    sc = build_scenario({"name": "north", "origin": {"lat": 60.39, "lon": 5.32, "heading_deg": 90.0, "utm_zone": 32},
                         "lanes": {"width": 3.5, "same_direction": 1, "opposing": 1, "ego": 1},
                         "road": [{"type": "straight", "length": 40}], "speed": [{"from": 0, "kmh": 36}]})
    simulate(sc, "reference", 0, taps=[MessageRecorder([BagSink(tmp_path / "bag")])])
    origin = (float(sc.hdmap.route.x[0]), float(sc.hdmap.route.y[0]))
    imu, rpy, truth = {}, {}, []
    with AnyReader([tmp_path / "bag"]) as reader:
        for c, ns, raw in reader.messages():
            if c.topic not in (TOPICS.imu, TOPICS.imu_rpy, TOPICS.truth):
                continue
            msg = reader.deserialize(raw, c.msgtype)
            if c.topic == TOPICS.imu:
                imu[ns] = msg.orientation
            elif c.topic == TOPICS.imu_rpy:
                rpy[ns] = msg.vector.z
            else:
                truth.append((ns, origin[0] + msg.pose.position.x, origin[1] + msg.pose.position.y))
    assert len(imu) > 50 and imu.keys() == rpy.keys()
    stamps = np.array([p[0] for p in truth])
    gaps = []
    for ns, q in imu.items():
        assert q.x == 0.0 and q.y == 0.0 and q.z**2 + q.w**2 == pytest.approx(1.0, abs=1e-12)
        _, x, y = truth[int(np.argmin(np.abs(stamps - ns)))]  # the car within 25 ms (0.25 m: 3e-8 rad of gamma)
        gamma = meridian_convergence_utm(x, y, 32)
        gaps.append(wrap_angle(2.0 * math.atan2(q.z, q.w) - (rpy[ns] - gamma)))
        assert abs(gaps[-1]) < 1e-6, ns
    assert abs(np.mean(list(rpy.values())) - math.pi / 2) < 0.01  # /imu/rpy: the grid yaw, driving grid north

import math

import numpy as np
import pytest

from hybridtrack.geo import fix_to_utm, wgs84_to_utm
from hybridtrack.maps.scenario import GnssZone
from hybridtrack.sensors.gnss import (
    GnssConfig,
    SimulatedGnss,
    antenna_to_rear_axle,
    rear_axle_to_antenna,
    sim_time_of,
)
from hybridtrack.sensors.nmea import NmeaReader

X0, Y0 = wgs84_to_utm(35.70, 128.45)
ZONE = GnssZone(start=0.0, end=1.0, quality=1, hdop=4.5, drift=0.5)


def _drive(gnss, seconds, zone_until=0.0, zone=ZONE):
    reader = NmeaReader()
    fixes = []
    for k in range(int(seconds * 10)):
        t = k / 10
        for line in gnss.measure(t, X0, Y0, 10.0, 0.3, zone if t < zone_until else None):
            fix = reader.feed(line)
            if fix is not None:
                fixes.append(fix)
    assert reader.rejected == 0
    return fixes


def test_rtk_fixed_noise_matches_the_cep():
    fixes = _drive(SimulatedGnss(GnssConfig(), np.random.default_rng(0), 52), 60.0)
    assert {f.quality for f in fixes} == {4}
    err = np.array([np.subtract(fix_to_utm(f, 52), (X0, Y0)) for f in fixes])
    cep = np.median(np.hypot(err[:, 0], err[:, 1]))
    assert cep == pytest.approx(0.010 + 5e-3, rel=0.25)  # 1 cm + 1 ppm of a 5 km baseline
    assert sim_time_of(fixes[10]) == pytest.approx(1.0)


def test_degraded_zone_then_rtk_returns_after_10_to_60_s():
    gnss = SimulatedGnss(GnssConfig(), np.random.default_rng(3), 52)
    fixes = _drive(gnss, 90.0, zone_until=20.0)
    t = np.array([sim_time_of(f) for f in fixes])
    q = np.array([f.quality for f in fixes])
    hdop = np.array([f.hdop for f in fixes])
    inside = t < 20.0
    assert np.all(q[inside] == 1) and np.all(hdop[inside] > 3)
    err = np.array([np.hypot(*np.subtract(fix_to_utm(f, 52), (X0, Y0))) for f in fixes])
    assert err[(t > 15) & (t < 20)].mean() > 3.0  # drifted metres away
    back = t[(t >= 20.0) & (q == 4)][0]
    assert 30.0 <= back <= 80.0
    assert np.all(q[(t >= 20.0) & (t < back)] == 5)  # RTK float until then


def test_frozen_receiver_repeats_its_position():
    zone = GnssZone(start=0.0, end=1.0, quality=1, hdop=5.0, drift=0.0, freeze=True)
    fixes = _drive(SimulatedGnss(GnssConfig(), np.random.default_rng(1), 52), 5.0, zone_until=5.0, zone=zone)
    assert len({(f.lat, f.lon) for f in fixes}) == 1


def test_rmc_gives_the_antennas_doppler_velocity_with_its_noise_and_freezes_with_the_position():
    from hybridtrack.geo import course_to_grid_yaw, meridian_convergence

    def grid_yaw(course_deg):  # RMC's course is from true north: the grid's yaw, as dead reckoning reads it
        return course_to_grid_yaw(course_deg, meridian_convergence(35.70, 128.45, 52))

    velocity = (6.0, 8.0)  # [m/s] grid east, grid north: 10 m/s heading 53.13 deg from grid east
    gnss = SimulatedGnss(GnssConfig(), np.random.default_rng(3), 52, np.random.default_rng(4))

    def epoch(receiver, t, **kw):
        reader, fix = NmeaReader(), None
        for line in receiver.measure(t, X0, Y0, 10.0, 0.3, kw.pop("zone", None), **kw):  # yaw 0.3: not the course
            fix = reader.feed(line) or fix
        return reader.with_rmc(fix)

    fixes = [epoch(gnss, k / 10, velocity=velocity) for k in range(400)]
    speeds = np.array([f.speed for f in fixes if f.speed is not None])
    courses = np.array([grid_yaw(f.course) for f in fixes if f.course is not None])
    assert len(speeds) > 300 and abs(speeds.mean() - 10.0) < 0.02
    sigma = GnssConfig().velocity_sigma * gnss.hdop / GnssConfig().hdop_nominal  # per axis
    assert np.std(courses) == pytest.approx(sigma / 10.0, rel=0.3) and abs(courses.mean() - math.atan2(8, 6)) < 0.005
    plain = SimulatedGnss(GnssConfig(), np.random.default_rng(3), 52)  # no velocity given: the body's yaw, exactly
    assert grid_yaw(epoch(plain, 0.0).course) == pytest.approx(0.3, abs=1e-3)
    zone = GnssZone(start=0.0, end=1.0, quality=1, hdop=5.0, drift=0.0, freeze=True)
    frozen = {tuple(gnss.measure(k / 10, X0, Y0, 10.0 + k, 0.3, zone, velocity=(6.0 + k, 8.0))[1].split(",")[7:9])
              for k in range(20)}
    assert len(frozen) == 1  # speed and course stuck with the position


def test_same_seed_same_sentences():
    a = SimulatedGnss(GnssConfig(), np.random.default_rng(7), 52)
    b = SimulatedGnss(GnssConfig(), np.random.default_rng(7), 52)
    for k in range(50):
        zone = ZONE if 10 < k < 30 else None
        assert a.measure(k / 10, X0, Y0, 5.0, 0.1, zone) == b.measure(k / 10, X0, Y0, 5.0, 0.1, zone)


def test_lever_arm_round_trip():
    for yaw in (0.0, 1.0, -2.5, math.pi):
        ax, ay = rear_axle_to_antenna(10.0, 20.0, yaw, 2.775)
        assert math.hypot(ax - 10.0, ay - 20.0) == pytest.approx(2.775)
        assert antenna_to_rear_axle(ax, ay, yaw, 2.775) == pytest.approx((10.0, 20.0))
    assert rear_axle_to_antenna(0.0, 0.0, math.pi / 2, 2.0) == pytest.approx((0.0, 2.0))

"""The IMU yaw's bias learned from the RTK track (trackers/heading.py): it converges on straights and
curves, refuses a multipath jump, relearns a bias step, and never raises or turns NaN."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridtrack.sensors.imu import ImuSample
from hybridtrack.sensors.nmea import GnssFix
from hybridtrack.trackers.base import Observation
from hybridtrack.trackers.heading import HeadingBias, HeadingParams
from hybridtrack.trackers.localization import LocalizationParams, gnss_pose

LEVER = 1.5  # [m] antenna ahead of the rear axle
SIGMA = 0.013  # [m] per axis, the simulated RTK fixed noise


def drive(bias_of_t, duration: float = 20.0, v: float = 10.0, radius: float | None = None, seed: int = 0,
          tamper=None, estimator: HeadingBias | None = None, t0: float = 0.0, imu_lag: float = 0.0) -> HeadingBias:
    """The rear axle on a line (east) or a circle (left) at speed v, kinematic (no slip); the
    estimator fed at 20 Hz with the IMU yaw plus ``bias_of_t(t)`` and a 10 Hz RTK fix with noise,
    ``tamper(t, (x, y), quality)`` -> ((x, y), quality) for faults; ``imu_lag`` [s]: the IMU sample
    of each cycle is that long older than the cycle (and than a fix of the cycle), as where receiver
    and IMU are separate streams."""
    rng = np.random.default_rng(seed)
    est = estimator if estimator is not None else HeadingBias(LEVER, 0.0, 52)
    r = v / radius if radius else 0.0
    fix = None
    for k in range(int(duration * 20)):
        t = t0 + k * 0.05
        yaw = r * t
        if radius:
            x, y = radius * math.sin(yaw), radius * (1.0 - math.cos(yaw))
        else:
            x, y = v * t, 0.0
        if k % 2 == 0:  # a new fix every 0.1 s
            ant = (x + LEVER * math.cos(yaw) + rng.normal(0, SIGMA), y + LEVER * math.sin(yaw) + rng.normal(0, SIGMA))
            quality = 4
            if tamper is not None:
                ant, quality = tamper(t, ant, quality)
            fix = GnssFix(0.0, 35.7, 128.4, quality, 0.8, 14, stamp=t, utm=ant)
        imu = ImuSample(t - imu_lag, r * (t - imu_lag) + bias_of_t(t), r)
        est.update(Observation(t=t, speed=v, gnss=fix, imu=imu))
    return est


def test_a_constant_bias_is_learned_on_a_straight():
    b = math.radians(0.2)
    est = drive(lambda t: b)
    assert est.windows >= 8 and est.refused == 0
    assert abs(est.bias - b) < math.radians(0.05)
    assert math.sqrt(est.var) < math.radians(0.05)


def test_a_fix_newer_than_the_last_imu_sample_waits_for_the_imu():
    """A real stack's fix may reach the tracker before the IMU sample of its instant: it is laid on
    the odometry once the IMU has passed it, not dropped (with every fix dropped nothing is learned)."""
    b = math.radians(0.2)
    est = drive(lambda t: b, imu_lag=0.005)
    assert est.windows >= 8 and est.refused == 0
    assert abs(est.bias - b) < math.radians(0.05)


def test_the_bias_is_learned_on_a_curve_as_on_a_straight():
    b = math.radians(-0.15)
    est = drive(lambda t: b, radius=30.0, v=8.0)
    assert est.windows >= 8
    assert abs(est.bias - b) < math.radians(0.05)


def test_without_a_bias_it_learns_none():
    est = drive(lambda t: 0.0, seed=3)
    assert abs(est.bias) < math.radians(0.05)


def test_a_multipath_jump_with_quality_4_is_refused():
    b = math.radians(0.1)

    def jump(t, ant, quality):  # 3 m to the side for 1 s: "reliable" but wrong
        return ((ant[0], ant[1] + 3.0) if 10.0 <= t < 11.0 else ant), quality

    est = drive(lambda t: b, tamper=jump)
    assert est.refused >= 1
    assert abs(est.bias - b) < math.radians(0.05)


def test_a_step_of_the_bias_is_learned_afresh():
    est = drive(lambda t: math.radians(0.1) if t < 10.0 else math.radians(1.5), duration=25.0)
    assert est.refused >= 1
    assert abs(est.bias - math.radians(1.5)) < math.radians(0.1)


def test_a_frozen_fix_teaches_nothing():
    frozen = {}

    def freeze(t, ant, quality):
        return frozen.setdefault("at", ant), quality

    est = drive(lambda t: math.radians(0.3), tamper=freeze)
    assert est.windows == 0 and est.bias == 0.0


def test_rtk_float_fixes_are_not_used():
    est = drive(lambda t: math.radians(0.3), tamper=lambda t, ant, q: (ant, 5))
    assert est.windows == 0


@pytest.mark.parametrize("bad", [
    Observation(t=11.0, speed=10.0),
    Observation(t=11.0, speed=math.nan, imu=ImuSample(11.0, 0.0, 0.0)),
    Observation(t=11.0, speed=10.0, imu=ImuSample(11.0, math.nan, 0.0)),
    Observation(t=11.0, speed=10.0, imu=ImuSample(11.0, 0.0, math.inf)),
    Observation(t=11.0, speed=10.0, imu=ImuSample(11.0, 0.0, 0.0),
                gnss=GnssFix(0.0, None, None, 4, math.nan, 0, stamp=11.0, utm=(math.nan, 0.0))),
])
def test_bad_observations_start_the_odometry_afresh_and_never_raise(bad):
    est = drive(lambda t: math.radians(0.2), duration=10.0)
    before = est.bias
    est.update(bad)
    assert est.bias == before and math.isfinite(est.var)
    drive(lambda t: math.radians(0.2), duration=10.0, estimator=est, t0=12.0, seed=1)  # it learns on afterwards
    assert math.isfinite(est.bias) and abs(est.bias - math.radians(0.2)) < math.radians(0.05)


def test_heading_params_are_checked():
    with pytest.raises(ValueError, match="window"):
        HeadingParams(window=math.nan)
    with pytest.raises(ValueError, match="relearn"):
        HeadingParams(relearn=0)


def test_the_yaw_is_carried_to_the_cycle_time_only_when_asked():
    fix = GnssFix(0.0, 35.7, 128.4, 4, 0.8, 14, stamp=1.0, utm=(100.0, 200.0))
    obs = Observation(t=1.0, speed=0.0, gnss=fix, imu=ImuSample(0.99, 0.5, 0.4))  # 10 ms old, turning 0.4 rad/s
    assert gnss_pose(obs, LEVER, 52, LocalizationParams()).yaw == 0.5
    assert gnss_pose(obs, LEVER, 52, LocalizationParams(yaw_to_now=True)).yaw == pytest.approx(0.504)

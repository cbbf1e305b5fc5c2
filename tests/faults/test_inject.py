"""What each fault does to the measurements, and how a faulted run ends (in lane, safe stop, left the lane)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from hybridtrack.campaign.faults import outcome_of
from hybridtrack.faults import Fault, FaultInjector
from hybridtrack.geo import fix_to_utm
from hybridtrack.lanes.pipeline import LaneResult
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.observer.hybrid import IMPROVED, make_hybrid
from hybridtrack.sensors.gnss import GnssConfig, SimulatedGnss
from hybridtrack.sensors.imu import ImuSample
from hybridtrack.sensors.nmea import NmeaReader
from hybridtrack.sim.result import SafeState
from hybridtrack.sim.simulator import OUTAGE, Simulator, simulate
from hybridtrack.units import wrap_angle
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020
from hybridtrack.vehicle.actuator import SteeringActuator

X0, Y0 = 350_000.0, 4_000_000.0


def _epochs(faults, t_end=3.0, seed=0):
    """(t, fix) of a receiver standing at (X0, Y0) with the faults, read back through the NMEA reader."""
    inj = FaultInjector(faults, seed, "test")
    gnss = SimulatedGnss(GnssConfig(), np.random.default_rng(seed), 52)
    reader, out = NmeaReader(), []
    for k in range(int(t_end * 10)):
        t = 0.1 * k
        lines, _ = inj.nmea(t, gnss.measure(t, X0, Y0, 5.0, 0.0, OUTAGE if inj.gnss_outage(t) else None, inj.gnss(t)))
        fix = None
        for line in lines:
            fix = reader.feed(line) or fix
        out.append((t, fix))
    return out, reader


def test_multipath_moves_the_fix_its_magnitude_and_keeps_rtk_fixed():
    epochs, _ = _epochs([Fault("multipath", 1.0, 1.0, 6.0)])
    for t, fix in epochs:
        x, y = fix_to_utm(fix, 52)
        err = math.hypot(x - X0, y - Y0)
        assert fix.quality == 4
        assert (5.9 < err < 6.1) if 1.0 <= t < 2.0 else err < 0.1


def test_an_outage_gives_no_position_then_rtk_float_until_reacquired():
    epochs, _ = _epochs([Fault("gnss_outage", 0.5, 1.0)], t_end=4.0)
    q = {round(t, 1): fix.quality for t, fix in epochs}
    assert q[0.2] == 4 and q[1.0] == 0 and q[2.0] == 5 and q[3.9] == 5  # RTK fixed only after 10-60 s


def test_rtk_flapping_alternates_fixed_and_float():
    epochs, _ = _epochs([Fault("rtk_flap", 0.0, 20.0, 0.5)], t_end=20.0)
    qualities = [fix.quality for _, fix in epochs]
    assert {4, 5} <= set(qualities)
    assert sum(a != b for a, b in zip(qualities, qualities[1:], strict=False)) >= 10


def test_a_frozen_fix_repeats_its_position_with_fresh_times():
    epochs, _ = _epochs([Fault("frozen_fix", 1.0, 1.0)])
    frozen = [(fix.time_of_day, fix_to_utm(fix, 52)) for t, fix in epochs if 1.0 <= t < 2.0]
    assert len({p for _, p in frozen}) == 1 and len({tod for tod, _ in frozen}) == len(frozen)


def test_a_corrupt_burst_is_rejected_by_the_reader_and_a_hdop_spike_is_reported():
    epochs, reader = _epochs([Fault("nmea_corrupt", 1.0, 1.0, 1.0), Fault("hdop_spike", 2.0, 0.5, 9.0)])
    assert reader.rejected == 20  # every GGA and RMC of the burst: damaged or truncated
    assert all(fix is None for t, fix in epochs if 1.0 <= t < 2.0)
    assert all(fix.hdop >= 9.0 for t, fix in epochs if 2.0 <= t < 2.5)


def test_nmea_delay_and_frame_delay_are_extra_latency():
    inj = FaultInjector([Fault("nmea_delay", 1.0, 1.0, 0.8), Fault("frame_delay", 1.0, 1.0, 0.2)], 0, "test")
    assert inj.nmea(1.5, ["x"])[1] == 0.8 and inj.nmea(2.5, ["x"])[1] == 0.0
    assert inj.camera_delay(1.5) == 0.2 and inj.camera_delay(0.5) == 0.0


def test_camera_faults_erase_or_add_lane_pixels():
    from hybridtrack.sensors.camera import LaneFrame

    labels = np.zeros((590, 1640), np.uint8)
    labels[300:, 700:720] = 2
    frame = LaneFrame(0.0, labels, 2)
    occluded = FaultInjector([Fault("occlusion", 0.0, 1.0, 0.5)], 0, "t").frame(0.5, frame)
    assert (occluded.labels[300:, 700:720] == 0).all() and (labels[300:, 700:720] == 2).all()  # a copy
    blobs = FaultInjector([Fault("false_blobs", 0.0, 1.0, 4.0)], 0, "t").frame(0.5, LaneFrame(0.0, labels * 0, 0))
    assert blobs.labels.any()
    assert FaultInjector([Fault("camera_dropout", 0.0, 1.0)], 0, "t").camera_dropped(0.5)


def test_a_wrong_lane_path_is_shifted_one_lane_width_and_fails_equation_7():
    path = np.column_stack([np.linspace(2.0, 20.0, 31), np.zeros(31)])
    res = LaneResult(path=path, lane_reliability=1, offset_at_vehicle=0.0, lanes=(), lane_width=3.5, source="both")
    out = FaultInjector([Fault("wrong_lane", 0.0, 1.0, 1.0)], 0, "t").lanes(0.5, res)
    assert abs(abs(out.path[0, 1]) - 3.5) < 1e-9 and out.lane_reliability == 0


def test_imu_bias_wheel_dropout_and_a_slower_steering():
    inj = FaultInjector([Fault("imu_bias_step", 1.0, 5.0, 2.0), Fault("wheel_dropout", 2.0, 1.0),
                         Fault("actuator_delay", 0.0, 1.0, 0.2), Fault("actuator_rate", 0.0, 1.0, 0.5)], 0, "t")
    assert inj.imu(1.5, ImuSample(1.5, 0.1, 0.0)).yaw == pytest.approx(0.1 + math.radians(2.0))
    assert inj.wheel(1.9, 7.0) == 7.0 and inj.wheel(2.5, 3.0) == 7.0 and inj.wheel(3.5, 3.0) == 3.0
    act = SteeringActuator(IONIQ_ELECTRIC_2020, 0.01, inj.max_actuator_delay())
    act.degrade(*inj.actuator(0.5))
    for _ in range(25):
        act.push(0.1)
    assert act.delayed_command == 0.0  # 0.2 s more dead time: the command is not through after 0.25 s
    assert abs(act.rate(-1.0)) == pytest.approx(0.5 * IONIQ_ELECTRIC_2020.max_steer_rate)


def test_a_long_outage_ends_a_gps_trackers_drive_in_a_safe_stop():
    res = simulate("straight", "pp-gps", 0, faults=[Fault("gnss_outage", 3.0, 60.0)])
    assert outcome_of(res) == "safe_stop"
    assert SafeState.MINIMAL_RISK_STOP in set(res.safe_state.tolist())


def test_a_multipath_jump_believed_takes_pp_gps_out_of_its_lane_and_faults_from_the_file_are_applied():
    res = simulate("straight", "pp-gps", 0, faults=[Fault("multipath", 4.0, 3.0, 10.0)])
    assert outcome_of(res) == "left_lane"
    assert outcome_of(simulate("straight", "pp-gps", 0)) == "in_lane"


def _drive(scene, tracker, faults, until=None):
    sim = Simulator(scene, tracker, 0, faults=faults)
    while sim.step() and (until is None or sim.tick * sim.cfg.dt < until):
        pass
    return sim


def test_hybrid_does_not_believe_a_multipath_jump_that_keeps_rtk_fixed():
    sim = _drive("straight", "hybrid", [Fault("multipath", 4.0, 3.0, 10.0)])
    assert sim.success and sim.driver.dr.rejected_fixes >= 25  # the 30 fixes of the jump, less its first and last


def test_hybrid_learns_an_imu_bias_step_from_the_rtk_track():
    sim = _drive("straight", "hybrid", [Fault("imu_bias_step", 3.0, 20.0, -3.0)], until=12.0)
    assert sim.driver.dr.yaw_correction == pytest.approx(math.radians(-3.0), abs=math.radians(0.5))
    clean = _drive("straight", "hybrid", [], until=12.0)
    assert clean.driver.dr.yaw_correction == 0.0  # within the IMU's own accuracy: left alone


def test_hybrid_brakes_steering_on_its_best_pose_when_nothing_is_trusted_and_drives_on_when_it_can():
    faults = [Fault("gnss_outage", 4.0, 60.0), Fault("camera_dropout", 4.5, 3.0)]
    sim = _drive("intersection", "hybrid", faults)
    states = sim.recorder.arrays()["safe"]
    assert sim.success and SafeState.MINIMAL_RISK_STOP in set(states.tolist())
    steer = sim.recorder.arrays()["steer_cmd"][states == SafeState.MINIMAL_RISK_STOP]
    assert np.ptp(steer) > 0.0  # it steers through the stop, it does not hold the last command


def _dr_error(sim) -> float:
    """[m] how far the hybrid's dead-reckoned position is from the true rear axle now."""
    state = sim.model.state(sim.state_vec, sim.tick * sim.cfg.dt, sim.accel)
    z = sim.driver.dr.z
    return math.hypot(z[0] - state.x, z[1] - state.y)


def test_hybrid_finds_a_yaw_step_its_yaw_rate_did_not_see_even_without_gnss():
    faults = [Fault("gnss_outage", 3.0, 30.0), Fault("imu_bias_step", 5.0, 20.0, 3.0)]
    sim = _drive("straight", "hybrid", faults, until=8.0)
    assert math.degrees(sim.driver.dr.yaw_steps) == pytest.approx(3.0, abs=0.3)  # no RTK track to learn it from
    clean = _drive("roundabout", "hybrid", [])  # tight turns, the yaw's own noise: no step is found
    assert clean.success and clean.driver.dr.yaw_steps == 0.0


def test_hybrid_does_not_reanchor_on_a_frozen_fix_that_its_age_carries_forward():
    sim = _drive("straight", "hybrid", [Fault("frozen_fix", 3.0, 8.0)], until=10.5)
    assert sim.driver.dr.rejected_fixes >= 100 and _dr_error(sim) < 0.6  # one fix a cycle, for 8 s


def test_hybrid_follows_a_drifting_gyro_on_the_lane_and_with_weak_fixes():
    # inside the tunnel: no RTK, the lane bounds the pose, and the bias follows the drift
    sim = _drive("tunnel", "hybrid", [Fault("imu_drift", 8.0, 12.0, -0.3)], until=20.0)
    assert math.degrees(sim.driver.dr.z[2]) == pytest.approx(-0.3 * 12.0, abs=0.8) and _dr_error(sim) < 0.8
    # RTK fixed with a poor HDOP: not reliable to steer on, but it still bounds the dead-reckoned pose
    faults = [Fault("hdop_spike", 3.0, 15.0, 8.0), Fault("imu_drift", 3.0, 15.0, 0.3),
              Fault("camera_dropout", 3.0, 3.0)]
    sim = _drive("straight", "hybrid", faults, until=17.0)
    assert sim.success and _dr_error(sim) < 0.8


def test_hybrid_follows_a_drifting_gyro_on_the_receivers_doppler_course_without_rtk():
    # after a short outage the receiver is RTK float for 10-60 s; the gyro drifts at 0.3 deg/s in the
    # 53 m curve, where the lane does not bound the pose: the Doppler course keeps the heading
    faults = [Fault("gnss_outage", 3.0, 2.0), Fault("imu_drift", 6.0, 30.0, 0.3)]
    sim = _drive("steep_curve", "hybrid", faults, until=16.0)
    state = sim.model.state(sim.state_vec, sim.tick * sim.cfg.dt, sim.accel)
    heading = sim.latest_imu.yaw - sim.driver.dr.z[2]
    assert sim.latest_fix.quality == 5 and sim.driver.dr.source == "dead reckoning"
    assert math.degrees(abs(wrap_angle(heading - state.yaw))) < 0.5  # the heading kept ...
    assert _dr_error(sim) < 1.0  # ... and what it moved the car while lagging, left to the float fixes to correct
    assert math.degrees(sim.driver.dr.z[2]) == pytest.approx(0.3 * 10.0, abs=0.5)  # the drift so far
    blind = make_hybrid(IONIQ_ELECTRIC_2020, load_scenario("steep_curve").hdmap,
                        replace(IMPROVED, doppler_course=False, steer_rate=False))  # (the steering sees it too)
    assert not Simulator("steep_curve", blind, 0, faults=faults).run().success  # the turned heading: out of lane


def test_hybrid_follows_a_drifting_gyro_on_the_steering_in_an_outage_where_nothing_else_measures_it():
    # no GNSS at all, and the roundabout's arcs are too tight for the lane measurement: only the
    # yaw rate the steering gives shows the gyro's drift
    faults = [Fault("gnss_outage", 3.0, 60.0), Fault("imu_drift", 4.0, 60.0, 0.3)]
    errors = {}
    for steer_rate in (True, False):
        hybrid = make_hybrid(IONIQ_ELECTRIC_2020, load_scenario("roundabout").hdmap,
                             replace(IMPROVED, steer_rate=steer_rate))
        sim = _drive("roundabout", hybrid, faults, until=18.0)
        state = sim.model.state(sim.state_vec, sim.tick * sim.cfg.dt, sim.accel)
        errors[steer_rate] = math.degrees(abs(wrap_angle(sim.latest_imu.yaw - hybrid.dr.z[2] - state.yaw)))
        if steer_rate:
            assert math.degrees(hybrid.dr.drift) == pytest.approx(0.3, abs=0.05)
    assert errors[True] < 0.3 and errors[False] > 3.0  # 14 s of a 0.3 deg/s drift: 4.2 deg unless followed


def test_a_noisy_wheel_speed_in_a_tight_turn_is_no_gyro_drift():
    # the roundabout's arcs (10-11 deg of steering at 15 km/h) with the wheel speed 0.5 m/s noisy:
    # the steering's yaw rate scatters by about 2 deg/s, and its 3 s average by 0.2 deg/s, enough to
    # look like a drift; it is within the average's own scatter, so nothing is followed
    hybrid = make_hybrid(IONIQ_ELECTRIC_2020, load_scenario("roundabout").hdmap)
    sim = Simulator("roundabout", hybrid, 0, faults=[Fault("wheel_noise", 3.0, 60.0, 0.5)])
    seen, biases = [], []
    while sim.step():
        seen.append(hybrid.dr.drift)
        biases.append(abs(hybrid.dr.rate_bias))
    assert sim.success and not any(seen)
    assert math.degrees(max(biases)) > 0.1  # (the average did wander beyond the fixed threshold of 0.06 deg/s)


@pytest.mark.parametrize("scene", ["roundabout", "intersection", "shuttle"])
def test_the_steerings_yaw_rate_sees_no_drift_in_a_healthy_gyro(scene):
    hybrid = make_hybrid(IONIQ_ELECTRIC_2020, load_scenario(scene).hdmap)
    sim = Simulator(scene, hybrid, 0)
    seen = []
    while sim.step():
        seen.append(hybrid.dr.drift)
    assert sim.success and len(seen) > 100 and not any(seen)  # tight turns, speed, banks: within its noise


def test_hybrid_slows_for_the_curve_a_derated_steering_cannot_take_at_speed_and_keeps_its_lane():
    # the shuttle's second steep curve with the steering rate at 35 %: even the reference driver,
    # which knows the true state, leaves the lane there; the hybrid finds the derating from the
    # measured steering angle and caps its speed for the swings ahead (without the monitor it
    # could only try a minimal-risk stop)
    faults = [Fault("actuator_rate", 109.0, 6.0, 0.35)]
    reference = _drive("shuttle", "reference", faults, until=125.0)
    assert not reference.success
    sim = _drive("shuttle", "hybrid", faults, until=125.0)
    plain = _drive("shuttle", "hybrid", [], until=125.0)
    assert sim.success
    t, v = (plain.recorder.arrays()[k] for k in ("t", "v"))
    faulted = sim.recorder.arrays()["v"]
    window = (t >= 109.0) & (t <= 115.0)
    assert faulted[window].min() < 0.8 * v[window].min()  # slowed while derated
    assert SafeState.MINIMAL_RISK_STOP not in set(sim.recorder.arrays()["safe"].tolist())
    unaware = Simulator("shuttle", make_hybrid(IONIQ_ELECTRIC_2020, load_scenario("shuttle").hdmap,
                                               replace(IMPROVED, actuator_monitor=False)), 0, faults=faults)
    while unaware.step() and unaware.tick * unaware.cfg.dt < 125.0:
        pass
    assert SafeState.MINIMAL_RISK_STOP in set(unaware.recorder.arrays()["safe"].tolist())


def test_hybrid_finds_a_longer_steering_dead_time_and_steers_from_where_the_car_will_be():
    # 0.2 s more dead time on the shuttle's fast stretch (80-100 km/h, banked curves): without the
    # monitor pp-vision's weave grows past a metre (the hybrid's damped Stanley row then holds the
    # lane); with it the dead time is found from the measured steering angle and the trackers steer
    # from the pose the car reaches when their command takes effect
    faults = [Fault("actuator_delay", 200.0, 30.0, 0.2)]
    hdmap = load_scenario("shuttle").hdmap
    found, weave = {}, {}
    for monitor in (True, False):
        hybrid = make_hybrid(IONIQ_ELECTRIC_2020, hdmap, replace(IMPROVED, actuator_monitor=monitor))
        sim = Simulator("shuttle", hybrid, 0, faults=faults)
        found[monitor] = []
        while sim.step() and sim.tick * sim.cfg.dt < 233.0:
            if monitor and sim.tick * sim.cfg.dt >= 200.0:
                found[monitor].append(hybrid.actuator.extra)
        rec = sim.recorder.arrays()
        weave[monitor] = np.abs(rec["lateral"][(rec["t"] >= 200.0) & (rec["t"] <= 233.0)]).max()
        assert sim.success or not monitor
    assert weave[True] < 0.5 < 0.8 < weave[False]  # [m] the largest offset from the lane centre under the fault
    extra = np.array(found[True])  # each tick from the onset: found within 1 s and kept while the fault lasts
    assert np.all(extra[100:3000] == 0.2)

"""mpc-gps: its model against the matrix exponential, its plan on constructed poses, the closed
loop, the solver's failures falling back with the reason, and bad input refused."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.linalg import expm

from hybridtrack.errors import HybridtrackError, MapError, ObservationError
from hybridtrack.metrics import summarize
from hybridtrack.sensors.imu import ImuSample
from hybridtrack.sim import simulate
from hybridtrack.trackers import Observation, make_tracker
from hybridtrack.trackers.localization import Pose
from hybridtrack.trackers.mpc import MpcGps, MpcParams, discretise
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR
from tests.trackers import roads


@pytest.fixture(scope="module")
def road():
    return roads.road("line", [{"type": "straight", "length": 200}])


def test_the_discrete_model_is_the_matrix_exponential_of_the_continuous_one():
    v, b, tau, h = 8.0, 2.7, 0.08, 0.1
    A = np.array([[0.0, v, 0.0], [0.0, 0.0, b], [0.0, 0.0, -1.0 / tau]])
    M = np.zeros((4, 4))
    M[:3, :3], M[2, 3] = A, 1.0 / tau  # the input held over the step: an extra constant state
    E = expm(M * h)
    Phi, B = discretise(v, b, tau, h)
    assert np.allclose(Phi, E[:3, :3], atol=1e-12) and np.allclose(B, E[:3, 3], atol=1e-12)


def _obs(t, v, steer=0.0):
    return Observation(t=t, speed=v, imu=ImuSample(t, 0.0, 0.0), last_steer=steer)


def _mpc(road, x_off, y_off, yaw=0.0, v=8.0, params=None):
    """An MPC whose rear axle is x_off ahead of and y_off left of the route at station 50 m."""
    trk = MpcGps(CAR, road.hdmap, params)
    x0, y0, yaw0 = road.hdmap.pose_at(50.0)
    c, s = math.cos(yaw0), math.sin(yaw0)
    pose = Pose(x0 + x_off * c - y_off * s, y0 + x_off * s + y_off * c, yaw0 + yaw, v)
    trk.client.pose_source = lambda obs: pose  # the pose given (the GNSS pipeline is tested elsewhere)
    return trk


def test_it_steers_back_towards_the_route_and_plans_within_the_limits(road):
    left = _mpc(road, 0.0, 0.5).command(_obs(1.0, 8.0))
    right = _mpc(road, 0.0, -0.5).command(_obs(1.0, 8.0))
    assert left.ok and right.ok and left.reason == "" and left.steer < 0.0 < right.steer
    assert left.steer == pytest.approx(-right.steer, rel=1e-3)  # the problem is symmetric
    trk = _mpc(road, 0.0, 3.0)
    trk.command(_obs(1.0, 8.0))
    plan = trk._plan
    assert np.all(np.abs(plan) <= CAR.max_steer + 1e-9)
    rate = np.abs(np.diff(np.concatenate([[0.0], plan]))) / trk.p.step
    assert np.all(rate <= CAR.max_steer_rate * 1.01)  # OSQP's tolerance
    on = _mpc(road, 0.0, 0.0).command(_obs(1.0, 8.0))
    assert abs(on.steer) < 1e-4  # on the route, along it: nothing to do


def test_a_solver_failure_falls_back_with_its_reason(road):
    trk = _mpc(road, 0.0, 0.5, params=MpcParams(max_iter=1))  # OSQP cannot converge in one iteration
    first = trk.command(_obs(1.0, 8.0))
    assert first.ok and "no plan yet" in first.reason and first.steer == 0.0  # the straight's feedforward
    trk._solver.update_settings(max_iter=200)
    good = trk.command(_obs(1.05, 8.0, first.steer))
    assert good.reason == ""
    trk._solver.update_settings(max_iter=1)
    later = trk.command(_obs(1.25, 8.0, good.steer))
    assert "previous plan, 2 steps on" in later.reason and later.steer == pytest.approx(trk._plan[2])
    gone = trk.command(_obs(1.05 + 2.6, 8.0, later.steer))  # more than the 2.5 s horizon later
    assert "run out" in gone.reason and gone.steer == 0.0
    trk._solver.update_settings(max_iter=200)
    assert trk.command(_obs(3.7, 8.0, gone.steer)).reason == ""  # started cold: solved again


def test_mpc_closes_the_loop_tighter_and_smoother_than_stanley_gps():
    sc = roads.bend("bend", 60, 90, before=40)
    ref = simulate(sc, "reference", 0)
    mpc = summarize(simulate(sc, "mpc-gps", 0), ref)
    stanley = summarize(simulate(sc, "stanley-gps", 0), ref)
    assert mpc["success"] and stanley["success"]
    assert mpc["rmse_steer_deg"] < stanley["rmse_steer_deg"] and mpc["rmse_lateral_m"] <= stanley["rmse_lateral_m"]
    assert mpc["max_cross_track_m"] < 0.1


def test_bad_input_is_refused_by_name(road):
    with pytest.raises(HybridtrackError, match="needs an HDMap"):
        make_tracker("mpc-gps", CAR, None)
    with pytest.raises(HybridtrackError, match="horizon"):
        MpcGps(CAR, road.hdmap, MpcParams(horizon=1))
    hd = road.hdmap
    kappa = hd.route.kappa.copy()
    try:
        hd.route.kappa[5] = np.nan
        with pytest.raises(MapError, match="curvature"):
            MpcGps(CAR, hd)
    finally:
        hd.route.kappa[:] = kappa
    trk = make_tracker("mpc-gps", CAR, hd)
    with pytest.raises(ObservationError):
        trk.command(Observation(t=0.0, speed=math.nan))
    bad = _mpc(road, 0.0, 0.0, yaw=math.nan)  # a pose from a user's own source, not finite
    with pytest.raises(ObservationError, match="finite"):
        bad.command(_obs(1.0, 8.0))
    with pytest.raises(HybridtrackError, match="max_steer_rate"):
        MpcGps(dataclasses.replace(CAR, max_steer_rate=0.0), hd)

"""The closed loop: vehicle at 100 Hz, IMU 100 Hz, GNSS 10 Hz (NMEA text), camera ~33 Hz, each
tracker at its own rate, every measurement delivered after its latency.

A run ends where success is lost (the footprint leaves the lane corridor: a safety driver
takes over) or where the vehicle stops short of the finish. When the driving tracker gives no
command the named safe state takes over: hold the last steering for ``hold_time``, then a
minimal-risk stop. In shadow mode other trackers compute their commands from the same
observations without driving.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from hybridtrack.errors import HybridtrackError
from hybridtrack.geo import fix_to_utm
from hybridtrack.maps.scenario import Scenario, load_scenario
from hybridtrack.perception.render import RgbCamera
from hybridtrack.sensors.camera import CameraFaults, CameraModel
from hybridtrack.sensors.gnss import GnssConfig, SimulatedGnss, rear_axle_to_antenna, sim_time_of
from hybridtrack.sensors.imu import ImuConfig, SimulatedImu
from hybridtrack.sensors.nmea import NmeaReader
from hybridtrack.sensors.oracle import OracleSegmenter
from hybridtrack.sim.perception import check_perception, make_frame_pipeline
from hybridtrack.sim.result import LaneTrace, SafeState, ShadowTrace, SimResult
from hybridtrack.trackers.base import Observation, SteeringCommand, Tracker
from hybridtrack.trackers.registry import make_tracker
from hybridtrack.units import G
from hybridtrack.vehicle.actuator import SteeringActuator
from hybridtrack.vehicle.longitudinal import SpeedController, SpeedControllerParams
from hybridtrack.vehicle.models import Idx, VehicleModel
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020, VehicleParams

RUNOUT = 30.0  # [m] the last metres of a route are map run-out: a run is complete before them


@dataclass(frozen=True)
class SimConfig:
    dt: float = 0.01  # [s] vehicle model step (100 Hz)
    vehicle_model: str = "dynamic"  # or "kinematic"
    camera_every: int = 3  # vehicle ticks per camera frame (33.3 Hz)
    camera_latency: float = 0.033  # [s] exposure to lane-pipeline output
    camera_faults: CameraFaults = field(default_factory=CameraFaults)
    gnss: GnssConfig = field(default_factory=GnssConfig)
    imu: ImuConfig = field(default_factory=ImuConfig)
    speed: SpeedControllerParams = field(default_factory=SpeedControllerParams)
    camera: str = "auto"  # "on", "off", or "auto": on when a tracker reads the lanes
    hold_time: float = 1.0  # [s] hold the last steering before a minimal-risk stop
    wheel_speed_sigma: float = 0.02  # [m/s]
    max_time: float = 600.0  # [s]


def _seeded(seed: int, n: int) -> list[np.random.Generator]:
    """Independent generators per noise source, all from one seed."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


def simulate(scenario: Scenario | str, tracker: str | Tracker, seed: int = 0, *,
             perception: str = "oracle", shadows: list[str] | None = None,
             vehicle: VehicleParams = IONIQ_ELECTRIC_2020, config: SimConfig | None = None,
             lane_pipeline=None) -> SimResult:
    """Run one closed-loop drive of ``tracker`` on ``scenario`` and return its SimResult.

    ``shadows``: names of trackers that compute commands from the same observations without
    driving. ``lane_pipeline``: a callable turning a camera LaneFrame into a lane measurement;
    it runs on every frame when given or when a tracker needs the camera.
    """
    cfg = config or SimConfig()
    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    check_perception(perception)  # before anything is built, with or without a camera
    driver = make_tracker(tracker, vehicle, sc.hdmap) if isinstance(tracker, str) else tracker
    shadow_trackers = [make_tracker(n, vehicle, sc.hdmap) for n in (shadows or [])]
    # the names the results are filed under: as asked for (a plugin's path, an entry point's name)
    label = {id(driver): tracker if isinstance(tracker, str) else driver.name,
             **{id(t_): n for t_, n in zip(shadow_trackers, shadows or [], strict=True)}}
    everyone = [driver, *shadow_trackers]
    needs = set().union(*(t.needs for t in everyone))
    if cfg.camera not in ("auto", "on", "off"):
        raise HybridtrackError(f"SimConfig.camera must be auto, on or off, got {cfg.camera!r}")
    use_camera = cfg.camera == "on" or (cfg.camera == "auto" and ("camera" in needs or lane_pipeline is not None))
    if use_camera and lane_pipeline is None:
        lane_pipeline = make_frame_pipeline(vehicle, perception)

    rng_gnss, rng_imu, rng_cam, rng_wheel = _seeded(seed, 4)
    hdmap = sc.hdmap
    model = VehicleModel(vehicle, cfg.vehicle_model)
    actuator = SteeringActuator(vehicle, cfg.dt)
    speed_ctl = SpeedController(hdmap.speed_limit, cfg.speed)
    gnss = SimulatedGnss(cfg.gnss, rng_gnss, sc.utm_zone)
    imu = SimulatedImu(cfg.imu, rng_imu)
    reader = NmeaReader()
    camera = CameraModel.from_vehicle(vehicle)
    oracle = None
    if use_camera:
        oracle = (OracleSegmenter(camera, hdmap, cfg.camera_faults, rng_cam, reuse_image=True) if perception == "oracle"
                  else RgbCamera(hdmap, cfg.camera_faults, rng_cam))  # (each frame is processed before the next)

    # initial pose from the start spec
    st0 = sc.start
    x0, y0, path_yaw0 = hdmap.pose_at(st0.s, st0.lateral)
    yaw0 = path_yaw0 + st0.yaw
    v0 = st0.speed if st0.speed is not None else speed_ctl.target(st0.s)
    state_vec = model.initial(x0, y0, yaw0, v0)
    for t_ in everyone:
        t_.reset(0.0)
    actuator.reset(0.0)

    finish = max(hdmap.length - RUNOUT, st0.s + 1.0)
    n_max = int(cfg.max_time / cfg.dt)
    gnss_every = max(1, round(1.0 / (cfg.gnss.rate_hz * cfg.dt)))
    imu_every = max(1, round(1.0 / (cfg.imu.rate_hz * cfg.dt)))
    ctrl_every = {id(t_): max(1, round(1.0 / (t_.rate_hz * cfg.dt))) for t_ in everyone}
    footprint = np.array(vehicle.footprint())

    rec = {k: [] for k in ("t", "x", "y", "yaw", "v", "steer", "steer_cmd", "yaw_rate", "slip", "accel",
                           "s", "lateral", "path_yaw", "active", "safe", "gq", "hdop")}
    active_names = [driver.name]
    shadow_rec = {label[id(t_)]: ([], [], [], []) for t_ in shadow_trackers}
    control_t, control_us = [], []
    shadow_errors: dict[str, str] = {}
    lane_results, lane_arrivals, dropped_frames = [], [], 0
    perception_ms: list[float] = []  # wall time of each frame's lane measurement (inference + lane step)
    queue: list = []  # (arrival time, seq, kind, payload)
    seq = 0
    latest_fix = latest_imu = latest_lanes = None
    steer_cmd = 0.0
    last_ok_t = 0.0
    safe = SafeState.TRACKING
    s_hint = st0.s
    success, failed_at, reason = True, None, None
    accel = 0.0
    active = 0

    for tick in range(n_max):
        t = tick * cfg.dt
        state = model.state(state_vec, t, accel)
        proj = hdmap.project(state.x, state.y, s_hint)
        s_hint = proj.s

        # --- safety: the footprint must stay inside the lane corridor ---
        over_left, over_right = hdmap.corridor_excess(state.x, state.y, state.yaw, footprint, proj.s)
        if over_left > 0.0 or over_right > 0.0:
            side = "centre line / left limit" if over_left > over_right else "curb / right limit"
            success, failed_at = False, proj.s
            reason = f"footprint crossed the {side} at s = {proj.s:.1f} m ({safe.label})"
            break
        if proj.s >= finish:
            break
        if safe is SafeState.STOPPED and state.v < 0.05:
            success, failed_at = False, proj.s
            reason = f"stopped by the minimal-risk manoeuvre at s = {proj.s:.1f} m"
            break

        # --- sensors: measure now, deliver after the latency ---
        if tick % imu_every == 0:
            sample = imu.measure(t, state.yaw, state.yaw_rate)
            heapq.heappush(queue, (t + cfg.imu.latency, seq, "imu", sample))
            seq += 1
        if tick % gnss_every == 0:
            ax, ay = rear_axle_to_antenna(state.x, state.y, state.yaw, vehicle.gnss_x)
            lines = gnss.measure(t, ax, ay, state.v, state.yaw, sc.gnss_zone_at(proj.s))
            heapq.heappush(queue, (t + cfg.gnss.latency, seq, "gnss", lines))
            seq += 1
        if use_camera and tick % cfg.camera_every == 0:
            # the frame is processed now, while its image is hot in the cache, and its result delivered
            # after the latency: the same results in the same order as processing it on arrival
            frame = oracle.render(t, state.x, state.y, state.yaw, proj.s, proj.lateral)
            if frame.dropped:
                measured = None
            else:
                t_lanes = time.perf_counter()
                measured = (lane_pipeline(frame), (time.perf_counter() - t_lanes) * 1e3)
            heapq.heappush(queue, (t + cfg.camera_latency, seq, "camera", measured))
            seq += 1
        while queue and queue[0][0] <= t + 1e-9:
            _, _, kind, payload = heapq.heappop(queue)
            if kind == "imu":
                latest_imu = payload
            elif kind == "gnss":
                for line in payload:
                    rejected = reader.rejected
                    fix = reader.feed(line)
                    if reader.rejected > rejected:
                        latest_fix = None  # a damaged sentence: no trusted fix until a good one arrives
                    if fix is not None:  # the vehicle's GNSS driver: stamp and UTM, once per fix
                        utm = fix_to_utm(fix, sc.utm_zone) if fix.has_position else None
                        latest_fix = replace(fix, stamp=sim_time_of(fix), utm=utm)
            elif payload is not None:
                latest_lanes = payload[0]
                perception_ms.append(payload[1])
                lane_results.append(latest_lanes)
                lane_arrivals.append(t)
            else:
                dropped_frames += 1

        # --- control ---
        wheel = max(state.v + float(rng_wheel.normal(0.0, cfg.wheel_speed_sigma)), 0.0)
        obs = None
        for trk in everyone:
            if tick % ctrl_every[id(trk)]:
                continue
            if obs is None:  # one observation per tick, shared by every tracker that runs in it
                obs = Observation(t=t, speed=wheel, gnss=latest_fix, imu=latest_imu, lanes=latest_lanes,
                                  truth=state, last_steer=steer_cmd)
                blind = Observation(t=t, speed=wheel, gnss=latest_fix, imu=latest_imu, lanes=latest_lanes,
                                    truth=None, last_steer=steer_cmd)  # what a tracker without privileged access sees
            o = obs if "truth" in trk.needs else blind
            t0 = time.perf_counter_ns()
            if trk is driver:
                cmd = _safe_command(trk, o)
            else:  # a shadow that crashes must not end the run it watches: no command, the error kept
                try:
                    cmd = _safe_command(trk, o)
                except Exception as exc:  # noqa: BLE001
                    shadow_errors.setdefault(label[id(trk)], f"{type(exc).__name__}: {exc}")
                    cmd = SteeringCommand(None, source=trk.name, reason="crashed")
            elapsed = (time.perf_counter_ns() - t0) / 1e3
            if trk is driver:
                control_t.append(t)
                control_us.append(elapsed)
                if cmd.ok:
                    steer_cmd, last_ok_t, safe = cmd.steer, t, SafeState.TRACKING
                    src = cmd.source or driver.name
                    if src not in active_names:
                        active_names.append(src)
                    active = active_names.index(src)
                elif safe is SafeState.TRACKING:
                    safe = SafeState.HOLD
                if safe is SafeState.HOLD and t - last_ok_t > cfg.hold_time:
                    safe = SafeState.MINIMAL_RISK_STOP
            else:
                tr = shadow_rec[label[id(trk)]]
                tr[0].append(t)
                tr[1].append(proj.s)
                tr[2].append(cmd.steer if cmd.ok else np.nan)
                tr[3].append(steer_cmd)
        if safe >= SafeState.MINIMAL_RISK_STOP:  # steering held
            accel = speed_ctl.stop_accel(state.v)
            if state.v <= 0.05:
                safe = SafeState.STOPPED
        else:
            accel = speed_ctl.accel(proj.s, wheel)

        # --- record, then integrate ---
        for k, val in (("t", t), ("x", state.x), ("y", state.y), ("yaw", state.yaw), ("v", state.v),
                       ("steer", state.steer), ("steer_cmd", steer_cmd), ("yaw_rate", state.yaw_rate),
                       ("slip", state.slip), ("accel", accel), ("s", proj.s), ("lateral", proj.lateral),
                       ("path_yaw", proj.yaw), ("active", active if safe is SafeState.TRACKING else -1),
                       ("safe", int(safe)),
                       ("gq", latest_fix.quality if latest_fix else -1),
                       ("hdop", latest_fix.hdop if latest_fix else np.nan)):
            rec[k].append(val)
        actuator.push(steer_cmd)
        bank = float(sc.bank[proj.index]) if len(sc.bank) else 0.0
        state_vec = model.step(state_vec, actuator.rate(state_vec[Idx.steer]), accel, cfg.dt,
                               a_lat=G * math.sin(bank))
    else:
        success, failed_at, reason = False, s_hint, f"time limit of {cfg.max_time:.0f} s reached"

    arr = {k: np.asarray(v) for k, v in rec.items()}
    shadows_out = {name: ShadowTrace(*(np.asarray(a, dtype=float) for a in tr))
                   for name, tr in shadow_rec.items()}
    return SimResult(
        scenario=sc, vehicle=vehicle, tracker=label[id(driver)], seed=seed, perception=perception,
        t=arr["t"], x=arr["x"], y=arr["y"], yaw=arr["yaw"], v=arr["v"], steer=arr["steer"],
        steer_cmd=arr["steer_cmd"], yaw_rate=arr["yaw_rate"], slip=arr["slip"], accel=arr["accel"],
        s=arr["s"], lateral=arr["lateral"], path_yaw=arr["path_yaw"], active=arr["active"].astype(int),
        active_names=active_names, safe_state=arr["safe"].astype(int), gnss_quality=arr["gq"].astype(int),
        gnss_hdop=arr["hdop"].astype(float), nmea_rejected=reader.rejected,
        control_t=np.asarray(control_t), control_us=np.asarray(control_us), shadows=shadows_out,
        success=success, failed_at_m=failed_at, failure_reason=reason, finish_m=finish,
        lanes=LaneTrace.collect(lane_results, lane_arrivals, dropped_frames) if use_camera else None,
        extras={"switch_log": list(getattr(driver, "switches", [])), "perception_ms": perception_ms,
                "shadow_errors": shadow_errors},
    )


def _safe_command(trk: Tracker, obs: Observation) -> SteeringCommand:
    """A tracker fault inside the loop becomes "no command", never a NaN or an exception."""
    try:
        cmd = trk.command(obs)
    except HybridtrackError as exc:
        return SteeringCommand(None, source=trk.name, reason=str(exc))
    if cmd.steer is not None and not math.isfinite(cmd.steer):
        return SteeringCommand(None, source=trk.name, reason="non-finite steering")
    return cmd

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

from hybridtrack.errors import HybridtrackError, PluginError
from hybridtrack.faults.inject import FaultInjector
from hybridtrack.faults.model import Fault, FaultSchedule, scene_key
from hybridtrack.geo import fix_to_utm
from hybridtrack.maps.scenario import GnssZone, Scenario, load_scenario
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
OUTAGE = GnssZone(start=0.0, end=0.0, quality=0, hdop=99.0, drift=0.0)  # a gnss_outage fault, as the receiver sees it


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


def _seeded(seed: int, scenario: str, n: int) -> list[np.random.Generator]:
    """Independent generators per noise source, from the seed and the scenario's name (no stream
    is shared between scenes)."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence([seed, scene_key(scenario)]).spawn(n)]


def simulate(scenario: Scenario | str, tracker: str | Tracker, seed: int = 0, *,
             perception: str = "oracle", shadows: list[str] | None = None,
             vehicle: VehicleParams = IONIQ_ELECTRIC_2020, config: SimConfig | None = None,
             lane_pipeline=None, taps: list | None = None, faults: FaultSchedule | list[Fault] | None = None
             ) -> SimResult:
    """Run one closed-loop drive of ``tracker`` on ``scenario`` and return its SimResult
    (``Simulator(...).run()``; the arguments are the Simulator's)."""
    return Simulator(scenario, tracker, seed, perception=perception, shadows=shadows, vehicle=vehicle,
                     config=config, lane_pipeline=lane_pipeline, taps=taps, faults=faults).run()


class Recorder:
    """The per-tick record of a run (one list per quantity, arrays at the end)."""

    KEYS = ("t", "x", "y", "yaw", "v", "steer", "steer_cmd", "yaw_rate", "slip", "accel", "s", "lateral", "path_yaw",
            "active", "safe", "gq", "hdop")

    def __init__(self):
        self.columns: dict[str, list] = {k: [] for k in self.KEYS}
        self._appends = [self.columns[k].append for k in self.KEYS]  # in KEYS order

    def add(self, t: float, state, steer_cmd: float, accel: float, proj, active: int, safe: SafeState, fix) -> None:
        for append, val in zip(self._appends, (
                t, state.x, state.y, state.yaw, state.v, state.steer, steer_cmd, state.yaw_rate, state.slip, accel,
                proj.s, proj.lateral, proj.yaw, active if safe is SafeState.TRACKING else -1, int(safe),
                fix.quality if fix else -1, fix.hdop if fix else np.nan), strict=True):
            append(val)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.columns.items()}


class Simulator:
    """One closed-loop drive, tick by tick (``step``), for a driving tracker and its shadows.

    ``shadows``: names of trackers that compute commands from the same observations without
    driving. ``lane_pipeline``: a callable turning a camera LaneFrame into a lane measurement;
    it runs on every frame when given or when a tracker needs the camera. ``taps``: listeners to
    every message (a bag recorder, bags/recorder.py), called as ``start(sim)``, ``frame(arrival,
    frame)`` when a camera frame is taken, ``imu(t, sample)`` and ``nmea(t, line, fix)`` when a
    sample or sentence arrives (``fix``: what the GNSS driver read from it, or None),
    ``control(t, wheel_speed, state, commands)`` every cycle, and ``finish(sim)``. ``faults``: fault
    events (a FaultSchedule or a list of Fault) on top of the scenario's own (its ``faults:`` key);
    a command with ``stop`` set is a tracker's minimal-risk stop: it steers, and the car brakes.

    Examples
    --------
    >>> sim = Simulator("straight", "reference", seed=0)
    >>> ticks = 0
    >>> while sim.step():
    ...     ticks += 1
    >>> res = sim.result()
    >>> res.success, round(float(res.s[-1])), ticks == len(res.t)
    (True, 170, True)
    """

    def __init__(self, scenario: Scenario | str, tracker: str | Tracker, seed: int = 0, *,
                 perception: str = "oracle", shadows: list[str] | None = None,
                 vehicle: VehicleParams = IONIQ_ELECTRIC_2020, config: SimConfig | None = None, lane_pipeline=None,
                 taps: list | None = None, faults: FaultSchedule | list[Fault] | None = None):
        cfg = self.cfg = config or SimConfig()
        sc = self.scenario = load_scenario(scenario) if isinstance(scenario, str) else scenario
        check_perception(perception)  # before anything is built, with or without a camera
        self.seed, self.perception, self.vehicle = seed, perception, vehicle
        driver = self.driver = make_tracker(tracker, vehicle, sc.hdmap) if isinstance(tracker, str) else tracker
        self.shadow_trackers = [make_tracker(n, vehicle, sc.hdmap) for n in (shadows or [])]
        # the names the results are filed under: as asked for (a plugin's path, an entry point's name)
        self.label = {id(driver): tracker if isinstance(tracker, str) else driver.name,
                      **{id(t_): n for t_, n in zip(self.shadow_trackers, shadows or [], strict=True)}}
        everyone = self.everyone = [driver, *self.shadow_trackers]
        needs = set().union(*(t.needs for t in everyone))
        if cfg.camera not in ("auto", "on", "off"):
            raise HybridtrackError(f"SimConfig.camera must be auto, on or off, got {cfg.camera!r}")
        wanted = "camera" in needs or lane_pipeline is not None
        self.use_camera = cfg.camera == "on" or (cfg.camera == "auto" and wanted)
        if self.use_camera and lane_pipeline is None:
            lane_pipeline = make_frame_pipeline(vehicle, perception)
        self.lane_pipeline = lane_pipeline

        rng_gnss, rng_imu, rng_cam, self.rng_wheel, rng_doppler = _seeded(seed, sc.name, 5)
        events = [*sc.faults, *(faults.faults if isinstance(faults, FaultSchedule) else faults or ())]
        self.fault_events = events
        self.injector = FaultInjector(events, seed, sc.name) if events else None
        hdmap = self.hdmap = sc.hdmap
        self.model = VehicleModel(vehicle, cfg.vehicle_model)
        self.actuator = SteeringActuator(vehicle, cfg.dt,
                                         self.injector.max_actuator_delay() if self.injector else 0.0)
        self.speed_ctl = SpeedController(hdmap.speed_limit, cfg.speed)
        self.gnss = SimulatedGnss(cfg.gnss, rng_gnss, sc.utm_zone, rng_doppler)
        self.imu = SimulatedImu(cfg.imu, rng_imu)
        self.reader = NmeaReader()
        self.oracle = None
        if self.use_camera:
            # (one image, drawn again every frame: each frame is processed before the next)
            self.oracle = (OracleSegmenter(CameraModel.from_vehicle(vehicle), hdmap, cfg.camera_faults, rng_cam,
                                           reuse_image=True) if perception == "oracle"
                           else RgbCamera(hdmap, cfg.camera_faults, rng_cam, vehicle))

        # initial pose from the start spec
        st0 = sc.start
        x0, y0, path_yaw0 = hdmap.pose_at(st0.s, st0.lateral)
        v0 = st0.speed if st0.speed is not None else self.speed_ctl.target(st0.s)
        self.state_vec = self.model.initial(x0, y0, path_yaw0 + st0.yaw, v0)
        for t_ in everyone:
            t_.reset(0.0)
        self.actuator.reset(0.0)

        self.finish = max(hdmap.length - RUNOUT, st0.s + 1.0)
        self.n_max = int(cfg.max_time / cfg.dt)
        self.gnss_every = max(1, round(1.0 / (cfg.gnss.rate_hz * cfg.dt)))
        self.imu_every = max(1, round(1.0 / (cfg.imu.rate_hz * cfg.dt)))
        self.ctrl_every = {id(t_): max(1, round(1.0 / (t_.rate_hz * cfg.dt))) for t_ in everyone}
        self.footprint = np.array(vehicle.footprint())

        self.recorder = Recorder()
        self.active_names = [driver.name]
        self.shadow_rec = {self.label[id(t_)]: ([], [], [], []) for t_ in self.shadow_trackers}
        self.control_t, self.control_us = [], []
        self.shadow_errors: dict[str, str] = {}
        self.lane_results, self.lane_arrivals, self.dropped_frames = [], [], 0
        self.perception_ms: list[float] = []  # wall time of each frame's lane measurement (inference + lane step)
        self.queue: list = []  # (arrival time, seq, kind, payload)
        self._gnss_arrival = self._camera_arrival = -1.0  # the last arrivals (a fault's delay keeps them in order)
        self.seq = 0
        self.latest_fix = self.latest_imu = self.latest_lanes = None
        self.steer_cmd = 0.0
        self.last_ok_t = 0.0
        self.safe = SafeState.TRACKING
        self.s_hint = st0.s
        self.success, self.failed_at, self.reason = True, None, None
        self.accel = 0.0
        self.speed_cap: float | None = None  # [m/s] the driving tracker's speed cap, from its last command
        self.active = 0
        self.tick = 0
        self.ended = False
        self.taps = list(taps or [])  # listeners to every message and command (a bag recorder): see the docstring
        for tap in self.taps:
            tap.start(self)

    def run(self) -> SimResult:
        while self.step():
            pass
        return self.result()

    def step(self) -> bool:
        """One vehicle tick (``SimConfig.dt``): the safety check, the sensors, the trackers due, the
        record, the integration. False once the run has ended (then nothing more happens). A tick
        that raises (a driving tracker's crash) ends the run: it is not resumed half-done."""
        if self.ended:
            return False
        try:
            return self._tick()
        except BaseException as exc:
            self.success, self.failed_at = False, self.s_hint
            self.reason = f"the run raised {type(exc).__name__}: {exc}"
            self._end()  # the taps close what they hold (a bag keeps what was recorded up to here)
            raise

    def _tick(self) -> bool:
        tick, cfg = self.tick, self.cfg
        if tick >= self.n_max:
            self.success, self.failed_at = False, self.s_hint
            self.reason = f"time limit of {cfg.max_time:.0f} s reached"
            self._end()
            return False
        t = tick * cfg.dt
        hdmap, safe = self.hdmap, self.safe
        state = self.model.state(self.state_vec, t, self.accel)
        proj = hdmap.project(state.x, state.y, self.s_hint)
        self.s_hint = proj.s

        # --- safety: the footprint must stay inside the lane corridor ---
        over_left, over_right = hdmap.corridor_excess(state.x, state.y, state.yaw, self.footprint, proj.s)
        if over_left > 0.0 or over_right > 0.0:
            side = "centre line / left limit" if over_left > over_right else "curb / right limit"
            self.success, self.failed_at = False, proj.s
            self.reason = f"footprint crossed the {side} at s = {proj.s:.1f} m ({safe.label})"
        elif proj.s >= self.finish:
            pass
        elif safe is SafeState.STOPPED and state.v < 0.05:
            self.success, self.failed_at = False, proj.s
            self.reason = f"stopped by the minimal-risk manoeuvre at s = {proj.s:.1f} m"
        else:
            self._sense(tick, t, state, proj)
            self._control(tick, t, state, proj)
            # --- record, then integrate ---
            self.recorder.add(t, state, self.steer_cmd, self.accel, proj, self.active, self.safe, self.latest_fix)
            if self.injector is not None:
                self.actuator.degrade(*self.injector.actuator(t))
            self.actuator.push(self.steer_cmd)
            bank = float(hdmap.bank[proj.index])
            self.state_vec = self.model.step(self.state_vec, self.actuator.rate(self.state_vec[Idx.steer]),
                                             self.accel, cfg.dt, a_lat=G * math.sin(bank))
            self.tick = tick + 1
            return True
        self._end()
        return False

    def _end(self) -> None:
        self.ended = True
        for tap in self.taps:
            tap.finish(self)

    def _antenna_velocity(self, state) -> tuple[float, float]:
        """[m/s] east and north: the centre of gravity's velocity (speed along yaw plus slip) and the
        yaw rate times the antenna's lever from it, what the receiver's Doppler solution measures."""
        lever = self.vehicle.gnss_x - self.vehicle.cg_to_rear
        along, across = state.v * math.cos(state.slip), state.v * math.sin(state.slip) + state.yaw_rate * lever
        c, sn = math.cos(state.yaw), math.sin(state.yaw)
        return c * along - sn * across, sn * along + c * across

    def _sense(self, tick: int, t: float, state, proj) -> None:
        """Measure now, deliver after the latency."""
        cfg, queue, inj = self.cfg, self.queue, self.injector
        if tick % self.imu_every == 0:
            sample = self.imu.measure(t, state.yaw, state.yaw_rate)
            if inj is not None:
                sample = inj.imu(t, sample)
            heapq.heappush(queue, (t + cfg.imu.latency, self.seq, "imu", sample))
            self.seq += 1
        if tick % self.gnss_every == 0:
            ax, ay = rear_axle_to_antenna(state.x, state.y, state.yaw, self.vehicle.gnss_x)
            velocity = self._antenna_velocity(state)
            zone = self.scenario.gnss_zone_at(proj.s)
            if inj is None:
                lines = self.gnss.measure(t, ax, ay, state.v, state.yaw, zone, velocity=velocity)
                arrival = t + cfg.gnss.latency
            else:
                zone = OUTAGE if inj.gnss_outage(t) else zone
                lines, late = inj.nmea(t, self.gnss.measure(t, ax, ay, state.v, state.yaw, zone, inj.gnss(t),
                                                            velocity))
                # a delay does not reorder the sentences: they arrive in order
                arrival = self._gnss_arrival = max(t + cfg.gnss.latency + late, self._gnss_arrival)
            heapq.heappush(queue, (arrival, self.seq, "gnss", lines))
            self.seq += 1
        if self.use_camera and tick % cfg.camera_every == 0:
            # the frame is processed now, while its image is hot in the cache, and its result delivered
            # after the latency: the same results in the same order as processing it on arrival
            frame = self.oracle.render(t, state.x, state.y, state.yaw, proj.s, proj.lateral)
            arrival = t + cfg.camera_latency
            if inj is not None:
                frame = replace(frame, labels=None, image=None) if inj.camera_dropped(t) else inj.frame(t, frame)
                arrival = self._camera_arrival = max(arrival + inj.camera_delay(t), self._camera_arrival)  # in order
            if self.taps and not frame.dropped:
                for tap in self.taps:
                    tap.frame(arrival, frame)
            if frame.dropped:
                measured = None
            else:
                t_lanes = time.perf_counter()
                lanes = self.lane_pipeline(frame)
                measured = (lanes if inj is None else inj.lanes(t, lanes), (time.perf_counter() - t_lanes) * 1e3)
            heapq.heappush(queue, (arrival, self.seq, "camera", measured))
            self.seq += 1
        reader = self.reader
        while queue and queue[0][0] <= t + 1e-9:
            _, _, kind, payload = heapq.heappop(queue)
            if kind == "imu":
                self.latest_imu = payload
                for tap in self.taps:
                    tap.imu(t, payload)
            elif kind == "gnss":
                for line in payload:
                    rejected = reader.rejected
                    fix = reader.feed(line)
                    if reader.rejected > rejected:
                        self.latest_fix = None  # a damaged sentence: no trusted fix until a good one arrives
                    if fix is not None:  # the vehicle's GNSS driver: stamp and UTM, once per fix
                        utm = fix_to_utm(fix, self.scenario.utm_zone) if fix.has_position else None
                        self.latest_fix = replace(fix, stamp=sim_time_of(fix), utm=utm)
                    for tap in self.taps:
                        tap.nmea(t, line, fix)
                self.latest_fix = reader.with_rmc(self.latest_fix)  # its epoch's RMC follows the GGA
            elif payload is not None:
                self.latest_lanes = payload[0]
                self.perception_ms.append(payload[1])
                self.lane_results.append(self.latest_lanes)
                self.lane_arrivals.append(t)
            else:
                self.dropped_frames += 1

    def _control(self, tick: int, t: float, state, proj) -> None:
        """Every tracker due this tick computes its command from one shared observation; the
        driver's becomes the steering, or the safe state takes over; then the speed command."""
        cfg, driver, label = self.cfg, self.driver, self.label
        wheel = max(state.v + float(self.rng_wheel.normal(0.0, cfg.wheel_speed_sigma)), 0.0)
        if self.injector is not None:
            wheel = self.injector.wheel(t, wheel)
        obs = blind = None
        steer_cmd, safe = self.steer_cmd, self.safe
        ran = {} if self.taps else None  # label -> command, for the taps
        for trk in self.everyone:
            if tick % self.ctrl_every[id(trk)]:
                continue
            if obs is None:  # one observation per tick, shared by every tracker that runs in it
                obs = Observation(t=t, speed=wheel, gnss=self.latest_fix, imu=self.latest_imu,
                                  lanes=self.latest_lanes, truth=state, last_steer=steer_cmd, steer_angle=state.steer)
                blind = Observation(t=t, speed=wheel, gnss=self.latest_fix, imu=self.latest_imu,  # no privileged access
                                    lanes=self.latest_lanes, truth=None, last_steer=steer_cmd, steer_angle=state.steer)
            o = obs if "truth" in trk.needs else blind
            t0 = time.perf_counter_ns()
            if trk is driver:
                try:
                    cmd = safe_command(trk, o)
                except Exception as exc:  # a bug in the tracker, not bad input: the run cannot go on
                    raise PluginError(f"tracker {label[id(trk)]!r} raised {type(exc).__name__}: {exc} "
                                      f"at t = {t:.2f} s") from exc
            else:  # a shadow that crashes must not end the run it watches: no command, the error kept
                try:
                    cmd = safe_command(trk, o)
                except Exception as exc:  # noqa: BLE001
                    self.shadow_errors.setdefault(label[id(trk)], f"{type(exc).__name__}: {exc}")
                    cmd = SteeringCommand(None, source=trk.name, reason="crashed")
            elapsed = (time.perf_counter_ns() - t0) / 1e3
            if ran is not None:
                ran[label[id(trk)]] = cmd
            if trk is driver:
                self.control_t.append(t)
                self.control_us.append(elapsed)
                self.speed_cap = cmd.speed if cmd.ok else None
                if cmd.ok and cmd.stop:  # the tracker's own minimal-risk stop: it steers, the car brakes
                    steer_cmd, self.last_ok_t = cmd.steer, t
                    safe = max(safe, SafeState.MINIMAL_RISK_STOP)
                elif cmd.ok:
                    steer_cmd, self.last_ok_t, safe = cmd.steer, t, SafeState.TRACKING
                    src = cmd.source or driver.name
                    if src not in self.active_names:
                        self.active_names.append(src)
                    self.active = self.active_names.index(src)
                elif safe is SafeState.TRACKING:
                    safe = SafeState.HOLD
                if safe is SafeState.HOLD and t - self.last_ok_t > cfg.hold_time:
                    safe = SafeState.MINIMAL_RISK_STOP
            else:
                tr = self.shadow_rec[label[id(trk)]]
                tr[0].append(t)
                tr[1].append(proj.s)
                tr[2].append(cmd.steer if cmd.ok else np.nan)
                tr[3].append(steer_cmd)
        if safe >= SafeState.MINIMAL_RISK_STOP:  # steering held
            self.accel = self.speed_ctl.stop_accel(state.v)
            if state.v <= 0.05:
                safe = SafeState.STOPPED
        else:
            self.accel = self.speed_ctl.accel(proj.s, wheel, self.speed_cap)
        self.steer_cmd, self.safe = steer_cmd, safe
        for tap in self.taps:
            tap.control(t, wheel, state, ran)

    def result(self) -> SimResult:
        """The run so far as a SimResult (complete once ``step`` has returned False)."""
        arr = self.recorder.arrays()
        shadows_out = {name: ShadowTrace(*(np.asarray(a, dtype=float) for a in tr))
                       for name, tr in self.shadow_rec.items()}
        return SimResult(
            scenario=self.scenario, vehicle=self.vehicle, tracker=self.label[id(self.driver)], seed=self.seed,
            perception=self.perception,
            t=arr["t"], x=arr["x"], y=arr["y"], yaw=arr["yaw"], v=arr["v"], steer=arr["steer"],
            steer_cmd=arr["steer_cmd"], yaw_rate=arr["yaw_rate"], slip=arr["slip"], accel=arr["accel"],
            s=arr["s"], lateral=arr["lateral"], path_yaw=arr["path_yaw"], active=arr["active"].astype(int),
            active_names=self.active_names, safe_state=arr["safe"].astype(int), gnss_quality=arr["gq"].astype(int),
            gnss_hdop=arr["hdop"].astype(float), nmea_rejected=self.reader.rejected,
            control_t=np.asarray(self.control_t), control_us=np.asarray(self.control_us), shadows=shadows_out,
            success=self.success, failed_at_m=self.failed_at, failure_reason=self.reason, finish_m=self.finish,
            lanes=(LaneTrace.collect(self.lane_results, self.lane_arrivals, self.dropped_frames)
                   if self.use_camera else None),
            extras={"switch_log": list(getattr(self.driver, "switches", [])), "perception_ms": self.perception_ms,
                    "shadow_errors": self.shadow_errors},
        )


def safe_command(trk: Tracker, obs: Observation) -> SteeringCommand:
    """A tracker fault inside the loop becomes "no command", never a NaN or an exception."""
    try:
        cmd = trk.command(obs)
    except HybridtrackError as exc:
        return SteeringCommand(None, source=trk.name, reason=str(exc))
    if not isinstance(cmd, tuple) or not hasattr(cmd, "steer"):
        raise PluginError(f"tracker {trk.name!r} returned {type(cmd).__name__}, not a SteeringCommand")
    if cmd.steer is not None and not math.isfinite(cmd.steer):
        return SteeringCommand(None, source=trk.name, reason="non-finite steering")
    if cmd.speed is not None and not (math.isfinite(cmd.speed) and cmd.speed >= 0.0):
        return cmd._replace(speed=None, reason=f"{cmd.reason} (speed cap {cmd.speed} ignored)".lstrip())
    return cmd

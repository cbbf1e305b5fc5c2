"""Every message of one simulated drive, into a ROS 2 bag (MCAP storage) or live to Foxglove: a tap on
the Simulator with sinks (docs/recording.md)."""

from __future__ import annotations

import json
import math
import shutil
import struct
from pathlib import Path

import cv2
import numpy as np

from hybridtrack.bags.messages import (
    BASE_FRAME,
    CAMERA_FRAME,
    CHOICE,
    COMMAND,
    MAP_FRAME,
    SENTENCE,
    TOPICS,
    Cdr,
    Topics,
    header,
    new,
    stamped,
    typestore,
)
from hybridtrack.bags.png import encode_png
from hybridtrack.errors import HybridtrackError
from hybridtrack.maps.geometry import SAMPLE_SPACING
from hybridtrack.sensors.camera import CameraModel

JPEG = [cv2.IMWRITE_JPEG_QUALITY, 92]  # a camera image (perception enet): lossy, as camera drivers send it
POSE_EVERY = 0.05  # [s] truth and tf: 20 Hz
GPS_PATH_EVERY = 0.5  # [s] the map's path ahead: 2 Hz
CAMERA_INFO_EVERY = 1.0  # [s]
VISION_PATH_EVERY = 0.1  # [s] the lane pipeline's path: at most 10 Hz (every frame's is in the label images)
_ZEROS9 = (0.0,) * 9
MARKING_COLOURS = {0: (0.5, 0.5, 0.5, 0.4), 1: (1.0, 1.0, 1.0, 1.0), 2: (1.0, 1.0, 1.0, 0.7), 3: (0.8, 0.8, 0.6, 0.5)}


def _quaternion(m: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix whose columns are the child frame's axes in the parent's."""
    w = math.sqrt(max(1.0 + m[0, 0] + m[1, 1] + m[2, 2], 1e-12)) / 2.0
    return ((m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w), (m[1, 0] - m[0, 1]) / (4 * w), w)


def _jpeg(image: np.ndarray) -> bytes:
    ok, data = cv2.imencode(".jpg", image, JPEG)
    if not ok:
        raise HybridtrackError(f"a camera image of shape {image.shape} could not be encoded as JPEG")
    return data.tobytes()


def run_meta(sim) -> dict:
    """What replay needs to rebuild the run: the scenario (its name, file or map route), the seed,
    the trackers, the clock."""
    sc = sim.scenario
    ref = sc.map_ref or ({"builtin": sc.name} if sc.source.endswith("(built-in)")
                         else {"file": str(Path(sc.source).resolve())})
    return {"recorder": "hybridtrack sim", "scenario": sc.name, "scenario_ref": ref, "seed": sim.seed,
            "tracker": sim.label[id(sim.driver)], "shadows": [sim.label[id(t)] for t in sim.shadow_trackers],
            "perception": sim.perception, "dt": sim.cfg.dt, "utm_zone": sc.utm_zone,
            "map_origin_utm": [float(sc.hdmap.route.x[0]), float(sc.hdmap.route.y[0])]}


# an MCAP Message record's head (opcode 5, its length, then channel id, sequence, log and publish time)
_MCAP_MESSAGE = struct.Struct("<BQHIQQ")
_CHUNK_BYTES = 2**20  # rosbags' McapWriter closes a chunk past this


class BagSink:
    """A ROS 2 bag folder in MCAP storage (replaced if it exists), written with rosbags' Writer.

    ``write`` is the writer's own ``Writer.write`` and ``McapWriter.write`` in one step, for the
    connections this sink added: the same bookkeeping, the record's head in one ``struct`` pack
    (rosbags checks the connection against its list and packs six fields one by one: about 5 us
    a message, this 1). The bag is byte for byte the one rosbags writes (tests/bags)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.writer, self.conn = None, {}

    def open(self, store) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        if self.path.exists():
            shutil.rmtree(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.store = store
        st = self.writer.storage  # rosbags' own write where its storage is not the one this fast path knows
        known = all(hasattr(st, a) for a in ("chunk", "channel_stats", "message_start_time", "close_chunk")) and all(
            hasattr(self.writer, a) for a in ("counts", "min_timestamp", "max_timestamp"))
        self.write = self._write if known and self.writer.compression_mode.name == "NONE" else self._write_rosbags

    def add(self, topic: str, msgtype: str) -> None:
        self.conn[topic] = self.writer.add_connection(topic, msgtype, typestore=self.store)

    def _write_rosbags(self, topic: str, ns: int, data: bytes) -> None:
        self.writer.write(self.conn[topic], ns, data)

    def _write(self, topic: str, ns: int, data: bytes) -> None:
        cid = self.conn[topic].id
        w = self.writer  # rosbags' Writer.write and McapWriter.write, as they do it
        w.counts[cid] += 1
        if ns < w.min_timestamp:
            w.min_timestamp = ns
        if ns > w.max_timestamp:
            w.max_timestamp = ns
        st = w.storage
        chunk = st.chunk
        if ns < st.message_start_time:
            st.message_start_time = ns
        if ns > st.message_end_time:
            st.message_end_time = ns
        st.channel_stats[cid] += 1
        if ns < chunk.message_start_time:
            chunk.message_start_time = ns
        if ns > chunk.message_end_time:
            chunk.message_end_time = ns
        bio = chunk.bio
        chunk.msgs[cid].append((ns, bio.tell()))
        bio.write(_MCAP_MESSAGE.pack(5, 22 + len(data), cid, 0, ns, ns))
        bio.write(data)
        if bio.tell() > _CHUNK_BYTES:
            st.close_chunk()

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None


class MessageRecorder:
    """Sends every message a drive produces, serialised as ROS 2 CDR, to its sinks (a tap on the
    Simulator)."""

    def __init__(self, sinks: list, topics: Topics = TOPICS):
        self.sinks, self.topics = sinks, topics
        self.store = typestore()
        self.open = False
        self.count = 0

    @property
    def path(self) -> Path | None:
        """The bag folder, when one of the sinks is a bag."""
        return next((sink.path for sink in self.sinks if isinstance(sink, BagSink)), None)

    # --- the Simulator's tap ---
    def start(self, sim) -> None:
        for sink in self.sinks:
            sink.open(self.store)
        self.open = True
        tp = self.topics
        kinds = {tp.nmea: SENTENCE, tp.fix: "sensor_msgs/msg/NavSatFix", tp.imu: "sensor_msgs/msg/Imu",
                 tp.imu_rpy: "geometry_msgs/msg/Vector3Stamped", tp.labels: "sensor_msgs/msg/CompressedImage",
                 tp.image: "sensor_msgs/msg/CompressedImage", tp.camera_info: "sensor_msgs/msg/CameraInfo",
                 tp.wheel: "geometry_msgs/msg/TwistStamped", tp.steering: COMMAND, tp.commands: COMMAND,
                 tp.choice: CHOICE, tp.vision_path: "nav_msgs/msg/Path", tp.gps_path: "nav_msgs/msg/Path",
                 tp.map: "visualization_msgs/msg/MarkerArray", tp.tf: "tf2_msgs/msg/TFMessage",
                 tp.truth: "geometry_msgs/msg/PoseStamped", tp.run: "std_msgs/msg/String"}
        if not sim.use_camera:  # no camera in this run: no image topics, so replay names what it lacks
            del kinds[tp.labels], kinds[tp.image], kinds[tp.vision_path], kinds[tp.camera_info]
        elif sim.perception == "enet":  # camera images, not label images
            del kinds[tp.labels]
        else:
            del kinds[tp.image]
        for topic, kind in kinds.items():
            for sink in self.sinks:
                sink.add(topic, kind)
        self.sim = sim
        self.origin = (float(sim.hdmap.route.x[0]), float(sim.hdmap.route.y[0]))  # the map frame's (0, 0) in UTM
        self.camera = CameraModel.from_vehicle(sim.vehicle)
        self._optical = _quaternion(self.camera.R.T)  # the camera's axes in base_link: x right, y down, z ahead
        self.frames: list = []  # (arrival, exposure, topic, format, encoded image) in arrival order
        self.last_lanes = None
        self.next_pose = self.next_gps_path = self.next_vision = self.next_info = 0.0
        self.last_steer = math.nan
        self._write(tp.run, 0.0, new(self.store, "std_msgs/msg/String", data=json.dumps(run_meta(sim))))
        self._write(tp.map, 0.0, self._map_markers(sim.hdmap))

    def frame(self, arrival: float, frame) -> None:
        if frame.labels is None:  # a camera image (perception enet): JPEG, as a camera driver sends it
            topic, fmt, data = self.topics.image, "jpeg", _jpeg(frame.image)
        else:  # a label image: lossless, 0.15 ms a frame (png.py)
            topic, fmt, data = self.topics.labels, "png", encode_png(frame.labels)
        self.frames.append((arrival, frame.stamp, topic, fmt, data))  # written when it arrives

    def imu(self, t: float, sample) -> None:
        yaw = sample.yaw  # orientation, its covariance, angular velocity, its covariance, linear acceleration, its
        # covariance (element 0 = -1: no linear acceleration in this message, as sensor_msgs/Imu defines)
        self._send(self.topics.imu, t, stamped(
            sample.stamp, BASE_FRAME, 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2), *_ZEROS9, 0.0, 0.0,
            sample.yaw_rate, *_ZEROS9, 0.0, 0.0, 0.0, -1.0, *_ZEROS9[1:]))
        self._send(self.topics.imu_rpy, t, stamped(sample.stamp, BASE_FRAME, 0.0, 0.0, yaw))

    def nmea(self, t: float, line: str, fix) -> None:
        tp = self.topics
        self._raw(tp.nmea, t, Cdr().header(t, "gnss").string(line))
        if fix is not None and fix.has_position:  # the fix the vehicle's GNSS driver read from it
            code = {0: -1, 1: 0, 2: 1}.get(fix.quality, 2)  # RTK (fixed or float) as GBAS: NavSatStatus has no finer
            var = (fix.hdop * 1.5) ** 2 if fix.hdop is not None else 0.0
            self._raw(tp.fix, t, Cdr().header(t, "gnss").scalar("b", code).scalar("H", 1)
                      .floats(fix.lat, fix.lon, 0.0, var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, 4 * var).scalar("B", 1))

    def control(self, t: float, wheel: float, state, commands: dict) -> None:
        tp, sim = self.topics, self.sim
        self._flush(t)
        self._send(tp.wheel, t, stamped(t, BASE_FRAME, wheel, 0.0, 0.0, 0.0, 0.0, 0.0))
        steer = float(sim.steer_cmd)
        if steer != self.last_steer or sim.label[id(sim.driver)] in commands:  # at the driver's rate, or a change
            self.last_steer = steer
            self._raw(tp.steering, t, self._command(t, sim.label[id(sim.driver)], sim.safe.label, True, steer, ""))
        for label, cmd in commands.items():
            self._raw(tp.commands, t, self._command(t, label, cmd.source or "", cmd.ok,
                                                    float(cmd.steer) if cmd.ok else 0.0, cmd.reason or ""))
        driver = sim.driver
        if sim.label[id(driver)] in commands and getattr(driver, "signals", None) is not None:
            gps, complex_road, lanes = driver.signals
            self._raw(tp.choice, t, Cdr().header(t, BASE_FRAME).string(driver.active or "")
                      .boolean(gps, complex_road, lanes))
        lanes = sim.latest_lanes
        fresh = lanes is not None and lanes is not self.last_lanes and lanes.path is not None
        if fresh and t + 1e-9 >= self.next_vision:
            self.last_lanes, self.next_vision = lanes, t + VISION_PATH_EVERY
            self._raw(tp.vision_path, t, self._path(lanes.path, t, BASE_FRAME, (0.0, 0.0)))
        if t + 1e-9 >= self.next_pose:
            self.next_pose += POSE_EVERY
            self._pose(t, state)
            if sim.use_camera and t + 1e-9 >= self.next_info:  # the lens, for Foxglove's 3D and image panels
                self.next_info += CAMERA_INFO_EVERY
                self._write(tp.camera_info, t, self._camera_info(t))
        if t + 1e-9 >= self.next_gps_path:
            self.next_gps_path += GPS_PATH_EVERY
            self._raw(tp.gps_path, t, self._path(sim.hdmap.global_path(sim.s_hint), t, MAP_FRAME, self.origin))

    def finish(self, sim) -> None:
        if not self.open:
            return
        self._flush(math.inf)
        for sink in self.sinks:
            sink.close()
        self.open = False

    # --- messages ---
    @staticmethod
    def _command(t: float, tracker: str, source: str, ok: bool, steer: float, reason: str) -> Cdr:
        return (Cdr().header(t, BASE_FRAME).string(tracker).string(source).boolean(ok).floats(steer)
                .string(reason))

    def _raw(self, topic: str, t: float, cdr: Cdr) -> None:
        self._send(topic, t, cdr.bytes())

    def _write(self, topic: str, t: float, msg) -> None:
        self._send(topic, t, bytes(self.store.serialize_cdr(msg, msg.__msgtype__)))

    def _send(self, topic: str, t: float, data: bytes) -> None:
        ns = round(t * 1e9)
        for sink in self.sinks:
            sink.write(topic, ns, data)
        self.count += 1

    def _flush(self, t: float) -> None:
        """Write the camera frames that have arrived by ``t`` (at their arrival times)."""
        while self.frames and self.frames[0][0] <= t + 1e-9:
            arrival, exposure, topic, fmt, data = self.frames.pop(0)
            self._raw(topic, arrival, Cdr().header(exposure, CAMERA_FRAME).string(fmt).octets(data))

    def _pose(self, t: float, state) -> None:
        x, y = state.x - self.origin[0], state.y - self.origin[1]
        qz, qw = math.sin(state.yaw / 2), math.cos(state.yaw / 2)
        self._send(self.topics.truth, t, stamped(t, MAP_FRAME, x, y, 0.0, 0.0, 0.0, qz, qw))
        cam = self.camera  # on the car, pitched down: an optical frame (z forward, x right, y down)
        self._raw(self.topics.tf, t, Cdr().count(3).header(t, MAP_FRAME).string(BASE_FRAME)
                  .floats(x, y, 0.0, 0.0, 0.0, qz, qw).header(t, BASE_FRAME).string(CAMERA_FRAME)
                  .floats(cam.x, cam.y, cam.height_m, *self._optical).header(t, BASE_FRAME).string("gnss")
                  .floats(self.sim.vehicle.gnss_x, 0.0, 1.5, 0.0, 0.0, 0.0, 1.0))  # the antenna, on the roof

    def _camera_info(self, t: float):
        st, cam = self.store, self.camera
        k = np.asarray(cam.K, dtype=float)
        p = np.zeros(12)
        p[[0, 1, 2, 4, 5, 6, 10]] = [k[0, 0], k[0, 1], k[0, 2], k[1, 0], k[1, 1], k[1, 2], 1.0]
        return new(st, "sensor_msgs/msg/CameraInfo", header=header(st, t, CAMERA_FRAME), height=cam.height,
                   width=cam.width, distortion_model="plumb_bob", d=np.zeros(5), k=k.ravel(), r=np.eye(3).ravel(),
                   p=p)

    @staticmethod
    def _path(points: np.ndarray, t: float, frame: str, origin: tuple[float, float]) -> Cdr:
        xy = np.asarray(points, dtype=float) - np.asarray(origin)
        return Cdr().header(t, frame).poses(t, frame, xy)

    def _map_markers(self, hdmap):
        st = self.store
        markers = []
        lines = [(hdmap.route.xy, "route", (0.2, 0.6, 1.0, 0.8), None)]
        lines += [(b.points, b.role, None, b.marking) for b in hdmap.boundaries]
        for k, (pts, ns, colour, marking) in enumerate(lines):
            step = max(1, int(round(1.0 / SAMPLE_SPACING)))  # a vertex a metre
            idx = np.arange(0, len(pts), step)
            points = [new(st, "geometry_msgs/msg/Point", x=float(pts[i, 0]) - self.origin[0],
                          y=float(pts[i, 1]) - self.origin[1]) for i in idx]
            rgba = [colour or MARKING_COLOURS[int(marking[i])] for i in idx]
            colours = [new(st, "std_msgs/msg/ColorRGBA", r=c[0], g=c[1], b=c[2], a=c[3]) for c in rgba]
            markers.append(new(st, "visualization_msgs/msg/Marker", header=header(st, 0.0, MAP_FRAME), ns=ns, id=k,
                               type=4, action=0, pose=new(st, "geometry_msgs/msg/Pose",
                                                          orientation=new(st, "geometry_msgs/msg/Quaternion", w=1.0)),
                               scale=new(st, "geometry_msgs/msg/Vector3", x=0.15), color=colours[0], points=points,
                               colors=colours, frame_locked=True))
        return new(st, "visualization_msgs/msg/MarkerArray", markers=markers)

"""Every message of one simulated drive, into a ROS 2 bag (MCAP storage) or live to Foxglove: a tap on
the Simulator with sinks (docs/recording.md).

North (SPEC section 13). A message in a geographic frame follows its standard; one in the map frame
follows the map. ``/imu/data`` (``sensor_msgs/Imu``) carries its orientation in ENU per REP 103:
a yaw from TRUE east, ``yaw_true = yaw_grid - gamma`` with gamma the meridian convergence at the
vehicle's position in the scenario's UTM zone (``geo.ConvergenceGrid``; -0.32 deg at the
DGIST campus, so a car heading grid east is recorded at +0.32 deg). ``/imu/rpy``
(``geometry_msgs/Vector3Stamped``, our own topic) carries the IMU's yaw in the map's grid exactly
as the simulator delivered it: replay of a simulator bag reads it and stays bit for bit (a
quaternion does not round-trip a float, nor would a convergence turned back). The NMEA sentences
are the receiver's (its RMC course already from true north), the NavSatFix carries no heading, and
the truth pose, tf and paths are in the map frame (grid).
"""

from __future__ import annotations

import itertools
import json
import math
import shutil
import struct
import threading
from collections import defaultdict, deque
from io import BytesIO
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
    choice,
    command,
    header,
    imu_yaw,
    new,
    stamped,
    typestore,
)
from hybridtrack.bags.png import encode_png, encode_slots, png_bound
from hybridtrack.errors import HybridtrackError
from hybridtrack.geo import ConvergenceGrid, grid_to_true_yaw
from hybridtrack.maps.geometry import SAMPLE_SPACING
from hybridtrack.sensors.camera import CameraModel
from hybridtrack.sensors.gnss import sim_time_of
from hybridtrack.vehicle.models import Idx

JPEG = [cv2.IMWRITE_JPEG_QUALITY, 92]  # a camera image (perception enet): lossy, as camera drivers send it
POSE_EVERY = 0.05  # [s] truth and tf: 20 Hz
# [m] a NavSatFix's horizontal sigma per unit of HDOP, by GGA quality: nmea_navsat_driver's defaults (epe_quality*)
NAVSAT_EPE = {1: 4.0, 2: 0.1, 4: 0.02, 5: 4.0}
GPS_PATH_EVERY = 0.5  # [s] the map's path ahead: 2 Hz
CAMERA_INFO_EVERY = 1.0  # [s]
VISION_PATH_EVERY = 0.1  # [s] the lane pipeline's path: at most 10 Hz (every frame's is in the label images)
IMAGE_WRITE_DELAY = 0.5  # [s] of the drive: a label image goes into the bag this long after it arrives (its PNG
# is made meanwhile on the encoding thread); its log time is still its arrival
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
    the trackers, the clock, the vehicle's name."""
    sc = sim.scenario
    ref = sc.map_ref or ({"builtin": sc.name} if sc.source.endswith("(built-in)")
                         else {"file": str(Path(sc.source).resolve())})
    return {"recorder": "hybridtrack sim", "scenario": sc.name, "scenario_ref": ref, "seed": sim.seed,
            "tracker": sim.label[id(sim.driver)], "shadows": [sim.label[id(t)] for t in sim.shadow_trackers],
            "perception": sim.perception, "dt": sim.cfg.dt, "utm_zone": sc.utm_zone, "vehicle": sim.vehicle.name,
            "map_origin_utm": [float(sc.hdmap.route.x[0]), float(sc.hdmap.route.y[0])]}


# an MCAP Message record's head (opcode 5, its length, then channel id, sequence, log and publish time)
_MCAP_MESSAGE = struct.Struct("<BQHIQQ")
_CHUNK_HEAD = struct.Struct("<QQQII")  # a Chunk record's first fields: times, uncompressed size, CRC 0, compression
_CHUNK_BYTES = 2**20  # rosbags' McapWriter closes a chunk past this
_DEFINITIONS: dict = {}  # (type store, message type) -> (the store, kept alive; definition; RIHS01 hash)


class BagSink:
    """A ROS 2 bag folder in MCAP storage (replaced if it exists), written with rosbags' Writer.

    ``write`` does what rosbags' ``Writer.write`` and ``McapWriter.write`` do, for the connections
    this sink added, in fewer steps: a message is its record (the head in one ``struct`` pack) and
    its entry in the chunk's message index; the counts and first and last times are taken from that
    index once a chunk (rosbags checks the connection against its list, updates seven counters
    and packs six fields one by one: about 5 us a message, this under 1). The bag is byte for byte
    the one rosbags writes (tests/bags)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.writer, self.conn, self.cid = None, {}, {}

    def open(self, store) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        if self.path.exists():
            shutil.rmtree(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.store = store
        st = self.writer.storage  # rosbags' own write where its storage is not the one this fast path knows
        known = all(hasattr(st, a) for a in ("chunk", "chunks", "bio", "compressor", "compression", "channel_stats",
                                             "message_start_time")) and all(
            hasattr(self.writer, a) for a in ("counts", "min_timestamp", "max_timestamp"))
        self.write = self._write if known and self.writer.compression_mode.name == "NONE" else self._write_rosbags
        if known:
            self._chunk_opened()

    def add(self, topic: str, msgtype: str) -> None:
        key = (id(self.store), msgtype)  # a type's definition and hash, made once (rosbags makes them every time)
        if key not in _DEFINITIONS:
            _DEFINITIONS[key] = (self.store, self.store.generate_msgdef(msgtype, ros_version=2)[0],
                                 self.store.hash_rihs01(msgtype))
        _, msgdef, rihs01 = _DEFINITIONS[key]
        self.conn[topic] = self.writer.add_connection(topic, msgtype, msgdef=msgdef, rihs01=rihs01)
        self.cid[topic] = self.conn[topic].id

    def _write_rosbags(self, topic: str, ns: int, data: bytes) -> None:
        self.writer.write(self.conn[topic], ns, data)

    def _write(self, topic: str, ns: int, data: bytes) -> None:
        cid, bio = self.cid[topic], self.bio
        self.msgs[cid].append((ns, bio.tell()))
        bio.write(_MCAP_MESSAGE.pack(5, 22 + len(data), cid, 0, ns, ns))
        bio.write(data)
        if bio.tell() > _CHUNK_BYTES:
            self._close_chunk()

    def _close_chunk(self) -> None:
        """rosbags' ``McapWriter.close_chunk`` (the chunk, its message indexes, its index entry), each
        message index packed in one step (rosbags packs its entries two numbers at a time)."""
        self._count_chunk()
        st = self.writer.storage
        chunk = st.chunk
        size = chunk.bio.tell()
        data = st.compressor(chunk.bio.getvalue())
        kind = st.compression.encode()
        rec = _CHUNK_HEAD.pack(chunk.message_start_time, chunk.message_end_time, size, 0, len(kind)) + kind
        rec += struct.pack("<Q", len(data)) + data
        chunk_start = st.bio.tell()
        st.bio.write(b"\x06" + struct.pack("<Q", len(rec)) + rec)
        chunk_end = st.bio.tell()
        offsets = []
        for cid, msgs in chunk.msgs.items():
            offsets.append((cid, st.bio.tell()))
            index = struct.pack(f"<HI{2 * len(msgs)}Q", cid, 16 * len(msgs), *itertools.chain.from_iterable(msgs))
            st.bio.write(b"\x07" + struct.pack("<Q", len(index)) + index)
        entry = BytesIO()
        entry.write(struct.pack("<QQQQI", chunk.message_start_time, chunk.message_end_time, chunk_start,
                                chunk_end - chunk_start, 10 * len(offsets)))
        for cid, offset in offsets:
            entry.write(struct.pack("<HQ", cid, offset))
        entry.write(struct.pack("<QI", st.bio.tell() - chunk_end, len(kind)) + kind
                    + struct.pack("<QQ", len(data), size))
        st.chunks.append(entry)
        st.chunk = type(chunk)(2**63 - 1, 0, BytesIO(), defaultdict(list))
        self._chunk_opened()

    def _chunk_opened(self) -> None:
        chunk = self.writer.storage.chunk
        self.bio, self.msgs = chunk.bio, chunk.msgs

    def _count_chunk(self) -> None:
        """The counts and first and last times rosbags keeps message by message, from the chunk's index."""
        w = self.writer
        st, chunk = w.storage, w.storage.chunk
        for cid, msgs in chunk.msgs.items():
            first, last = min(msgs)[0], max(msgs)[0]
            w.counts[cid] += len(msgs)
            st.channel_stats[cid] += len(msgs)
            chunk.message_start_time = min(chunk.message_start_time, first)
            chunk.message_end_time = max(chunk.message_end_time, last)
        st.message_start_time = min(st.message_start_time, chunk.message_start_time)
        st.message_end_time = max(st.message_end_time, chunk.message_end_time)
        w.min_timestamp = min(w.min_timestamp, chunk.message_start_time)
        w.max_timestamp = max(w.max_timestamp, chunk.message_end_time)

    def close(self) -> None:
        if self.writer is not None:
            if self.write == self._write and self.bio.tell():
                self._close_chunk()
            self.writer.close()
            self.writer = None


_POOLS: list = []  # (images, streams) of the encoding threads that have ended, for the next ones


class PngThread:
    """Label images to PNG on a thread of their own while the drive goes on (rosbag2's recorder,
    too, writes on a thread of its own). The images live in a pool: the oracle camera draws each
    frame straight into a free one (``OracleSegmenter.detach``), so no image is copied; the thread
    takes them in batches and writes each one's whole message (the CDR head given with it, then the
    PNG) into a row of its own, in one call that runs without Python's lock (png.py). The drive
    gives up the lock about once a batch and waits for the encoding only where no core is free; an
    image is free again once encoded (few images in use: the ones drawn stay in the caches), a row
    once its message is written."""

    SLOTS = 48  # images and rows at most (an image 1 MB, the rows above the horizon never touched)
    BATCH = 4
    HEAD = 256  # [bytes] room for a message's CDR head before its PNG

    def __init__(self, height: int, width: int):
        self.shape = (height, width)
        # the images and rows of a recording before, if there is one: their pages are in memory already (first
        # touched, a fresh image's 300 pages cost several ms), and its images above the horizon still all zeros
        spare = next((p for p in _POOLS if p[0].shape[1:] == self.shape), None)
        if spare is not None:
            _POOLS.remove(spare)
        else:
            spare = (np.zeros((self.SLOTS, height, width), dtype=np.uint8),
                     np.empty((self.SLOTS, self.HEAD + png_bound(height, width)), dtype=np.uint8))  # a few kB used
        self.pool, self.outs = spare
        self.images = [self.pool[k] for k in range(self.SLOTS)]
        self.starts = np.zeros(self.SLOTS, dtype=np.int64)
        self.sizes = np.zeros(self.SLOTS, dtype=np.int64)
        self.free = list(range(self.SLOTS - 1, -1, -1))  # images, taken from the end and given back to it
        self.free_rows = list(range(self.SLOTS - 1, -1, -1))
        self.dirty = [False] * self.SLOTS  # an image copied in: painted above the horizon, maybe
        self.done = [False] * self.SLOTS  # per row
        self.encoding: deque = deque()  # (image, row) submitted, in order
        self.pending: deque = deque()  # the same, not yet taken by the thread
        self.cv = threading.Condition()
        self.closed = self.urgent = False
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, name="hybridtrack-png", daemon=True)
        self.thread.start()

    def take(self) -> int | None:
        """A free image (all zeros above the horizon), or None when all are in use."""
        encoding, done = self.encoding, self.done
        while encoding and done[encoding[0][1]]:
            self.free.append(encoding.popleft()[0])
        if not self.free or not self.free_rows:
            return None
        k = self.free.pop()
        if self.dirty[k]:
            self.images[k].fill(0)
            self.dirty[k] = False
        return k

    def submit(self, k: int, head: bytes) -> int:
        """Encodes image ``k`` as a message of ``head`` (CDR, ending in the image's length: 4 bytes) and
        the PNG; returns the message's row."""
        r = self.free_rows.pop()
        self.outs[r, : len(head)] = np.frombuffer(head, dtype=np.uint8)
        self.starts[r] = len(head)
        self.done[r] = False
        self.encoding.append((k, r))
        self.pending.append((k, r))
        if len(self.pending) >= self.BATCH:
            with self.cv:
                self.cv.notify_all()
        return r

    def message(self, r: int) -> memoryview:
        """Row ``r``'s message, once encoded (valid until the row is used again: it is free now)."""
        if not self.done[r]:
            with self.cv:
                while not self.done[r]:
                    self.urgent = True
                    self.cv.notify_all()
                    self.cv.wait()
        if self.error is not None:
            raise self.error
        self.free_rows.append(r)
        start, size = int(self.starts[r]), int(self.sizes[r])
        out = self.outs[r]
        out[start - 4 : start] = np.frombuffer(struct.pack("<I", size), dtype=np.uint8)
        return memoryview(out[: start + size])

    def close(self) -> None:
        """Encodes what is left, then ends the thread."""
        with self.cv:
            self.closed = True
            self.cv.notify_all()
        self.thread.join()
        for k in range(self.SLOTS):  # clean above the horizon for the next recording
            if self.dirty[k]:
                self.images[k].fill(0)
        _POOLS.append((self.pool, self.outs))

    def _run(self) -> None:
        cv, pending = self.cv, self.pending
        while True:
            with cv:
                while not (len(pending) >= self.BATCH or (pending and (self.closed or self.urgent))):
                    if self.closed:
                        return
                    cv.wait()
                jobs = np.array(pending, dtype=np.int64)
                pending.clear()
                self.urgent = False
            try:
                encode_slots(self.pool, jobs[:, 0], jobs[:, 1], self.starts, self.outs, self.sizes)
            except Exception as exc:  # noqa: BLE001 (raised on the drive's thread, by message)
                self.error = exc
            with cv:
                for r in jobs[:, 1]:
                    self.done[r] = True
                cv.notify_all()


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
        self.writes = [sink.write for sink in self.sinks]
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
        self.convergence = ConvergenceGrid(sim.scenario.utm_zone)  # grid -> true east for the ENU orientation
        self.camera = CameraModel.from_vehicle(sim.vehicle)
        self._optical = _quaternion(self.camera.R.T)  # the camera's axes in base_link: x right, y down, z ahead
        self.frames: deque = deque()  # (arrival, exposure, topic, format, encoded image or slot, is slot), in order
        # label images encoded on a thread of their own and written IMAGE_WRITE_DELAY after they arrive (a bag's
        # bytes do not depend on the thread's timing); to a live view, at once, on this thread
        oracle = sim.oracle
        self.png = None
        if all(isinstance(sink, BagSink) for sink in self.sinks) and getattr(oracle, "owns", None) is not None:
            self.png = PngThread(oracle.camera.height, oracle.camera.width)
            self.drawing = self.png.take()  # the slot the oracle draws its next frame into
            oracle.detach(self.png.images[self.drawing])
        self.delay = IMAGE_WRITE_DELAY if self.png is not None else 0.0
        self.last_lanes = None
        self.next_pose = self.next_gps_path = self.next_vision = self.next_info = 0.0
        self.last_steer = math.nan
        self._write(tp.run, 0.0, new(self.store, "std_msgs/msg/String", data=json.dumps(run_meta(sim))))
        self._write(tp.map, 0.0, self._map_markers(sim.hdmap))

    def frame(self, arrival: float, frame) -> None:
        if frame.labels is None:  # a camera image (perception enet): JPEG, as a camera driver sends it
            self.frames.append((arrival, frame.stamp, self.topics.image, "jpeg", _jpeg(frame.image), False))
        elif self.png is None:  # a label image: lossless PNG, 0.1-0.15 ms a frame (png.py)
            self.frames.append((arrival, frame.stamp, self.topics.labels, "png", encode_png(frame.labels), False))
        else:  # on the encoding thread: the oracle draws its next frame into another slot meanwhile
            png, oracle, image = self.png, self.sim.oracle, frame.labels
            k = png.take()
            if k is None:  # every slot in flight: encoded here
                self.frames.append((arrival, frame.stamp, self.topics.labels, "png", encode_png(image), False))
                return
            if oracle.owns(image):
                oracle.detach(png.images[k])
                k, self.drawing = self.drawing, k
            else:  # a frame with a fault painted in (a copy)
                png.images[k][:] = image
                png.dirty[k] = True
            row = png.submit(k, Cdr().header(frame.stamp, CAMERA_FRAME).string("png").count(0).bytes())
            self.frames.append((arrival, frame.stamp, self.topics.labels, "png", row, True))

    def imu(self, t: float, sample) -> None:
        """``/imu/data`` in ENU (its yaw from true east: the sample's grid yaw less the convergence at the
        vehicle, its centre of gravity at delivery; gamma moves 1e-7 rad a metre, so which point of
        the car, and the 5 ms of latency, change nothing), and ``/imu/rpy`` with the grid yaw."""
        state = self.sim.state_vec
        yaw_enu = grid_to_true_yaw(sample.yaw, self.convergence(state[Idx.x], state[Idx.y]))
        self._send(self.topics.imu, t, imu_yaw(sample.stamp, BASE_FRAME, yaw_enu, sample.yaw_rate))
        self._send(self.topics.imu_rpy, t, stamped(sample.stamp, BASE_FRAME, 0.0, 0.0, sample.yaw))

    def nmea(self, t: float, line: str, fix) -> None:
        tp = self.topics
        self._raw(tp.nmea, t, Cdr().header(t, "gnss").string(line))
        if fix is not None and fix.has_position:  # the fix the vehicle's GNSS driver read from it
            code = {0: -1, 1: 0, 2: 1}.get(fix.quality, 2)  # RTK (fixed or float) as GBAS: NavSatStatus has no finer
            # as nmea_navsat_driver writes it: stamped when measured, sigma = HDOP x the quality's EPE [m]
            sigma = fix.hdop * NAVSAT_EPE.get(fix.quality, NAVSAT_EPE[1]) if fix.hdop is not None else 0.0
            var = sigma * sigma
            stamp = sim_time_of(fix)  # the receiver's measurement time (its GGA time of day), not the arrival
            self._raw(tp.fix, t, Cdr().header(stamp, "gnss").scalar("b", code).scalar("H", 1)
                      .floats(fix.lat, fix.lon, 0.0, var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, 4 * var).scalar("B", 1))

    def control(self, t: float, wheel: float, state, commands: dict) -> None:
        tp, sim = self.topics, self.sim
        self._flush(t)
        self._send(tp.wheel, t, stamped(t, BASE_FRAME, wheel, 0.0, 0.0, 0.0, 0.0, 0.0))
        steer, driver = float(sim.steer_cmd), sim.driver
        drove = sim.label[id(driver)] in commands
        if steer != self.last_steer or drove:  # at the driver's rate, or a change
            self.last_steer = steer
            self._send(tp.steering, t, command(t, BASE_FRAME, sim.label[id(driver)], sim.safe.label, True, steer, ""))
        for label, cmd in commands.items():
            self._send(tp.commands, t, command(t, BASE_FRAME, label, cmd.source or "", cmd.ok,
                                               float(cmd.steer) if cmd.ok else 0.0, cmd.reason or ""))
        if drove and getattr(driver, "signals", None) is not None:
            self._send(tp.choice, t, choice(t, BASE_FRAME, driver.active or "", *driver.signals))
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
        try:
            self._flush(math.inf)
        finally:
            if self.png is not None:
                self.png.close()
            for sink in self.sinks:
                sink.close()
            self.open = False

    # --- messages ---
    def _raw(self, topic: str, t: float, cdr: Cdr) -> None:
        self._send(topic, t, cdr.bytes())

    def _write(self, topic: str, t: float, msg) -> None:
        self._send(topic, t, bytes(self.store.serialize_cdr(msg, msg.__msgtype__)))

    def _send(self, topic: str, t: float, data: bytes) -> None:
        ns = round(t * 1e9)
        for write in self.writes:
            write(topic, ns, data)
        self.count += 1

    def _flush(self, t: float) -> None:
        """Write the camera frames that arrived by ``t`` minus the write delay (at their arrival times)."""
        frames = self.frames
        while frames and frames[0][0] + self.delay <= t + 1e-9:
            arrival, exposure, topic, fmt, data, slot = frames.popleft()
            if slot:  # the message, made on the encoding thread
                self._send(topic, arrival, self.png.message(data))
            else:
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

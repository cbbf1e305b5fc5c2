"""ROS 2 bags: recording a drive, replaying it bit for bit, bad bags, and NMEA logs."""

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags", reason="ROS 2 bags need the bags extra (pip install 'hybridtrack[bags]')")

from hybridtrack.bags import recording  # noqa: E402
from hybridtrack.bags.messages import (  # noqa: E402
    CHOICE,
    COMMAND,
    TOPICS,
    Cdr,
    choice,
    command,
    header,
    imu_yaw,
    new,
    stamped,
    typestore,
)
from hybridtrack.bags.replay import BagError, replay  # noqa: E402
from hybridtrack.errors import HybridtrackError  # noqa: E402
from hybridtrack.sim import simulate  # noqa: E402

NMEA = Path(__file__).resolve().parents[3] / "shared" / "data" / "nmea"


def _record(tmp_path, scenario, driver, shadows):
    taps = recording(tmp_path, scenario, driver, 0)
    result = simulate(scenario, driver, 0, shadows=shadows, taps=taps)
    return result, taps[0].path


@pytest.mark.slow
def test_a_recorded_drive_replays_to_the_shadow_commands_bit_for_bit(tmp_path):
    shadows = ["pp-vision", "pp-gps", "stanley-gps", "hybrid-paper", "hybrid"]
    res, bag = _record(tmp_path, "roundabout", "reference", shadows)
    again = simulate("roundabout", "reference", 0, shadows=shadows)  # recording changes nothing
    assert np.array_equal(res.steer, again.steer) and np.array_equal(res.x, again.x)
    out = replay(bag)  # the trackers, the map and the clock from the bag's run record
    assert sorted(out.traces) == sorted(shadows) and out.scenario == "roundabout"
    for name in shadows:
        sim, rep = res.shadows[name], out.traces[name]
        assert np.array_equal(sim.t, rep.t), name
        assert np.array_equal(sim.steer, np.asarray(rep.steer), equal_nan=True), name
    assert not any(out.counts.values()) and not out.errors
    assert {"/camera/camera_info", "/tf", "/map/lanes", "/hybridtrack/observer"} <= set(out.topics)
    hybrid = out.switches["hybrid"]
    assert hybrid and {"t", "from", "to", "why"} <= set(hybrid[0])


def test_replay_drives_the_trackers_under_one_blas_thread(monkeypatch):
    from threadpoolctl import threadpool_info

    import hybridtrack.bags.replay as module

    monkeypatch.setattr(module, "_replay", lambda *args: [pool["num_threads"] for pool in threadpool_info()])
    threads = replay("any.mcap")
    assert threads and set(threads) == {1}  # numpy's BLAS at least, as bench and campaign drive


@pytest.mark.slow
def test_the_driver_replayed_gives_the_steering_it_drove(tmp_path):
    res, bag = _record(tmp_path, "straight", "hybrid", [])
    out = replay(bag, ["hybrid", "stanley-gps"])
    assert out.rmse_steer_deg("hybrid") == 0.0  # the same inputs, the same commands
    assert out.rmse_steer_deg("stanley-gps") > 0.0
    t_d, s_d = out.driven
    assert np.all(np.isfinite(s_d)) and t_d[-1] == pytest.approx(res.t[-1], abs=0.02)
    summary = out.as_dict()["trackers"]["hybrid"]
    assert summary["commands"] + summary["no_command"] == len(out.traces["hybrid"].t) and summary["no_command"] == 1


@pytest.mark.slow
def test_camera_images_replay_through_enet_sad_as_they_drove(tmp_path):
    taps = recording(tmp_path, "straight", "reference", 0)
    res = simulate("straight", "reference", 0, shadows=["pp-vision"], perception="enet", taps=taps)
    out = replay(taps[0].path, ["pp-vision"], perception="enet")
    sim, rep = res.shadows["pp-vision"].steer, np.asarray(out.traces["pp-vision"].steer)
    assert np.array_equal(np.isnan(sim), np.isnan(rep))
    assert np.degrees(np.sqrt(np.nanmean((sim - rep) ** 2))) < 0.1  # JPEG frames: close, not bit for bit
    with pytest.raises(BagError, match="lacks /camera/lane_labels/compressed"):
        replay(taps[0].path, ["pp-vision"])  # this bag holds camera images, not label images


def test_bench_records_one_bag_per_drive(tmp_path):
    from hybridtrack.runs.reference import run_bench

    run_bench(["straight"], ["reference", "pp-gps"], seed=1, workers=1, record=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["straight_pp-gps_seed1", "straight_reference_seed1"]
    assert replay(tmp_path / "straight_pp-gps_seed1").rmse_steer_deg("pp-gps") == 0.0


def test_the_camera_frame_in_tf_is_the_camera_models_rotation():
    from hybridtrack.bags.recorder import _quaternion
    from hybridtrack.sensors.camera import CameraModel
    from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as CAR

    cam = CameraModel.from_vehicle(CAR)
    x, y, z, w = _quaternion(cam.R.T)
    m = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    assert np.allclose(m.T, cam.R, atol=1e-12) and math.isclose(x * x + y * y + z * z + w * w, 1.0)


def test_the_fast_cdr_writer_gives_rosbags_bytes():
    st = typestore()
    for t, frame, tracker, source, ok, steer, reason in ((0.05, "base_link", "hybrid", "pp-vision", True, 0.01, ""),
                                                          (12.34, "b", "a:b", "", False, 0.0, "no path ahead")):
        ours = Cdr().header(t, frame).string(tracker).string(source).boolean(ok).floats(steer).string(reason).bytes()
        theirs = st.serialize_cdr(new(st, COMMAND, header=header(st, t, frame), tracker=tracker, source=source,
                                      ok=ok, steer=steer, reason=reason), COMMAND)
        assert ours == bytes(theirs)
        for _ in range(2):  # the layout made, then reused
            assert command(t, frame, tracker, source, ok, steer, reason) == bytes(theirs)
            assert choice(t, frame, tracker, ok, not ok, True) == bytes(st.serialize_cdr(new(
                st, CHOICE, header=header(st, t, frame), active=tracker, gps_reliable=ok, complex_road=not ok,
                lane_reliable=True), CHOICE))
        v = new(st, "geometry_msgs/msg/Vector3", x=1.5, y=-2.0, z=0.25)
        twist = st.serialize_cdr(new(st, "geometry_msgs/msg/TwistStamped", header=header(st, t, frame),
                                     twist=new(st, "geometry_msgs/msg/Twist", linear=v)),
                                 "geometry_msgs/msg/TwistStamped")
        assert Cdr().header(t, frame).floats(1.5, -2.0, 0.25, 0.0, 0.0, 0.0).bytes() == bytes(twist)
        path = new(st, "nav_msgs/msg/Path", header=header(st, t, frame), poses=[
            new(st, "geometry_msgs/msg/PoseStamped", header=header(st, t, frame),
                pose=new(st, "geometry_msgs/msg/Pose", position=new(st, "geometry_msgs/msg/Point", x=x, y=1.0),
                         orientation=new(st, "geometry_msgs/msg/Quaternion", w=1.0))) for x in (1.0, 2.0)])
        cdr = Cdr().header(t, frame).count(2)
        for x in (1.0, 2.0):
            cdr.header(t, frame).floats(x, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        assert cdr.bytes() == bytes(st.serialize_cdr(path, "nav_msgs/msg/Path"))
        assert Cdr().header(t, frame).poses(t, frame, np.array([[1.0, 1.0], [2.0, 1.0]])).bytes() == cdr.bytes()
        assert stamped(t, frame, 1.5, -2.0, 0.25, 0.0, 0.0, 0.0) == bytes(twist)
        yaw, rate = 0.3 * t, -0.2
        sample = new(st, "sensor_msgs/msg/Imu", header=header(st, t, frame),
                     orientation=new(st, "geometry_msgs/msg/Quaternion", z=math.sin(yaw / 2), w=math.cos(yaw / 2)),
                     angular_velocity=new(st, "geometry_msgs/msg/Vector3", z=rate),
                     linear_acceleration_covariance=np.array([-1.0] + [0.0] * 8))
        assert imu_yaw(t, frame, yaw, rate) == bytes(st.serialize_cdr(sample, "sensor_msgs/msg/Imu"))
        fix = st.serialize_cdr(new(st, "sensor_msgs/msg/NavSatFix", header=header(st, t, frame),
                                   status=new(st, "sensor_msgs/msg/NavSatStatus", status=-1, service=1),
                                   latitude=49.0, longitude=8.4, position_covariance=np.arange(9.0),
                                   position_covariance_type=1), "sensor_msgs/msg/NavSatFix")
        ours = (Cdr().header(t, frame).scalar("b", -1).scalar("H", 1).floats(49.0, 8.4, 0.0, *np.arange(9.0))
                .scalar("B", 1).bytes())
        assert ours == bytes(fix)
        image = st.serialize_cdr(new(st, "sensor_msgs/msg/CompressedImage", header=header(st, t, frame),
                                     format="png", data=np.arange(7, dtype=np.uint8)),
                                 "sensor_msgs/msg/CompressedImage")
        assert Cdr().header(t, frame).string("png").octets(bytes(range(7))).bytes() == bytes(image)
    rng = np.random.default_rng(3)
    for n in (0, 1, 2, 31, 400):  # the vectorised poses, any length, any frame id's length
        xy = rng.normal(0.0, 500.0, (n, 2))
        for frame in ("map", "base_link", "x", "abcdefgh"):
            poses = [new(st, "geometry_msgs/msg/PoseStamped", header=header(st, 3.3, frame),
                         pose=new(st, "geometry_msgs/msg/Pose", position=new(st, "geometry_msgs/msg/Point", x=x, y=y),
                                  orientation=new(st, "geometry_msgs/msg/Quaternion", w=1.0))) for x, y in xy]
            theirs = st.serialize_cdr(new(st, "nav_msgs/msg/Path", header=header(st, 3.3, frame), poses=poses),
                                      "nav_msgs/msg/Path")
            assert Cdr().header(3.3, frame).poses(3.3, frame, xy).bytes() == bytes(theirs)


def test_the_sinks_fast_write_gives_the_bag_rosbags_writes(tmp_path, monkeypatch):
    """The same drive through BagSink's one-step write and through rosbags' Writer.write: the same
    files, byte for byte (several MCAP chunks: the label images fill 1 MiB in about 2 s)."""
    from hybridtrack.bags.recorder import BagSink

    fast = _record(tmp_path / "fast", "straight", "hybrid", [])[1]
    opened = BagSink.open

    def rosbags_write(self, store):
        opened(self, store)
        self.write = self._write_rosbags

    monkeypatch.setattr(BagSink, "open", rosbags_write)
    theirs = _record(tmp_path / "rosbags", "straight", "hybrid", [])[1]
    names = sorted(f.name for f in fast.iterdir())
    assert names == sorted(f.name for f in theirs.iterdir()) and len(names) == 2
    for name in names:
        assert (fast / name).read_bytes() == (theirs / name).read_bytes(), name


def test_the_label_images_in_the_bag_are_the_frames_driven(tmp_path, monkeypatch):
    """Frames with faults painted in (copies of the oracle's), and more frames in flight than the
    encoding thread has images for (encoded on the drive's thread then): each label image in the
    bag is the frame the lane pipeline saw, in order, at its arrival time."""
    from hybridtrack.bags.png import decode_png, encode_png
    from hybridtrack.bags.recorder import PngThread
    from hybridtrack.faults import Fault

    monkeypatch.setattr(PngThread, "SLOTS", 16)  # about as many as the frames in flight: now and then none free
    import hybridtrack.bags.recorder as recorder

    here = []  # the frames encoded on the drive's thread
    monkeypatch.setattr(recorder, "encode_png", lambda image: here.append(1) or encode_png(image))

    class Frames:  # a tap before the recorder: a copy of every frame
        def __init__(self):
            self.seen = []

        def frame(self, arrival, frame):
            self.seen.append((round(arrival * 1e9), frame.labels.copy()))

        def start(self, sim): ...
        def imu(self, t, sample): ...
        def nmea(self, t, line, fix): ...
        def control(self, t, wheel, state, commands): ...
        def finish(self, sim): ...

    faults = [Fault("false_blobs", 2.0, 2.0, 3.0), Fault("occlusion", 5.0, 1.0, 0.5)]
    taps = [Frames()] + recording(tmp_path, "straight", "hybrid", 0)
    simulate("straight", "hybrid", 0, taps=taps, faults=faults)
    seen, alone = taps[0].seen, Frames()
    simulate("straight", "hybrid", 0, taps=[alone], faults=faults)  # the frames of a drive not recorded
    assert len(alone.seen) == len(seen) and all(
        np.array_equal(a[1], b[1]) for a, b in zip(alone.seen, seen, strict=True))
    from rosbags.highlevel import AnyReader

    with AnyReader([taps[1].path]) as reader:
        conns = [c for c in reader.connections if c.topic == TOPICS.labels]
        stored = [(ts, decode_png(bytes(reader.deserialize(raw, c.msgtype).data)))
                  for c, ts, raw in reader.messages(connections=conns)]
    assert len(stored) == len(seen) > 400
    for (ts, image), (arrival, frame) in zip(stored, seen, strict=True):
        assert ts == arrival and np.array_equal(image, frame)
    assert sum(np.count_nonzero(f[:280]) > 0 for _, f in seen) > 10  # blobs painted above the horizon
    assert 0 < len(here) < len(seen)  # both ways: on the thread, and here where none was free


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory):
    """A short drive of stanley-gps (no camera), recorded."""
    folder = tmp_path_factory.mktemp("bags")
    taps = recording(folder, "straight", "stanley-gps", 3)
    simulate("straight", "stanley-gps", 3, taps=taps)
    return taps[0].path


def test_a_bag_without_the_topics_a_tracker_needs_names_what_it_has(small_bag):
    with pytest.raises(BagError, match=r"lacks /camera/lane_labels/compressed \(needed by pp-vision\).*"
                                       r"its topics: .*/gnss/nmea"):
        replay(small_bag, ["pp-vision"])
    with pytest.raises(BagError, match="reads the true state"):
        replay(small_bag, ["reference"])
    with pytest.raises(BagError, match="no such file"):
        replay(small_bag.parent / "nope", ["pp-gps"])
    renamed = replay(small_bag, ["stanley-gps"], topics=TOPICS)
    assert renamed.ticks > 100


def test_a_truncated_bag_is_a_clear_error(small_bag, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(small_bag, broken)
    mcap = next(broken.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    with pytest.raises(HybridtrackError, match="cannot be read"):
        replay(broken, ["stanley-gps"], scenario="straight")


def test_messages_out_of_order_and_jumps_in_time_are_counted(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    st = typestore()
    path = tmp_path / "jumpy"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        wheel = w.add_connection(TOPICS.wheel, "geometry_msgs/msg/TwistStamped", typestore=st)
        for topic, kind in ((TOPICS.nmea, "nmea_msgs/msg/Sentence"), (TOPICS.imu, "sensor_msgs/msg/Imu")):
            w.add_connection(topic, kind, typestore=st)  # there, but silent
        for k, t in enumerate([0.0, 0.05, 0.1, 2.0, 2.05]):  # a 1.9 s gap
            stamp_t = 0.02 if k == 2 else t  # and one header stamp behind its predecessor
            w.write(wheel, round(t * 1e9), Cdr().header(stamp_t, "base_link").floats(5.0, 0, 0, 0, 0, 0).bytes())
    out = replay(path, ["stanley-gps"], scenario="straight")  # the stamp that goes back is not a control instant
    assert out.ticks == 4 and out.counts["time jumps"] == 1 and out.counts["out of order on /vehicle/wheel_speed"] == 1
    assert all(math.isnan(s) for s in out.traces["stanley-gps"].steer)  # no GNSS in this bag: no command


def test_the_command_line_records_and_replays(tmp_path):
    from typer.testing import CliRunner

    from hybridtrack.cli.main import app

    runner = CliRunner()
    out = runner.invoke(app, ["sim", "straight", "--tracker", "pp-gps", "--record", str(tmp_path / "bags")])
    assert out.exit_code == 0, out.output
    bag = tmp_path / "bags" / "straight_pp-gps_seed0"
    assert (bag / "metadata.yaml").is_file()
    out = runner.invoke(app, ["replay", str(bag), "--json", str(tmp_path / "r.json"), "--plot",
                              str(tmp_path / "r.png")])
    assert out.exit_code == 0, out.output
    import json

    data = json.loads((tmp_path / "r.json").read_text())
    assert data["trackers"]["pp-gps"]["rmse_steer_vs_driven_deg"] == 0.0 and (tmp_path / "r.png").is_file()
    out = runner.invoke(app, ["replay", str(bag), "--topic", "nope=/x"])
    assert out.exit_code != 0 and "--topic must be KEY=NAME" in str(out.exception)


@pytest.mark.skipif(not NMEA.is_dir(), reason=f"the shared NMEA logs are not at {NMEA}")
def test_a_real_nmea_log_replays_as_a_gnss_reliability_timeline(tmp_path):
    from hybridtrack.bags.nmea_log import reliability_timeline

    rtk = reliability_timeline(NMEA / "nmea-rtk.log", tmp_path / "rtk.png")
    assert rtk["fixes"] > 100 and set(rtk["qualities"]) <= {"0", "1", "2", "4", "5"}
    assert 0.0 < rtk["reliable_fraction"] < 1.0 and rtk["outages"]  # RTK fixed only part of the time
    assert (tmp_path / "rtk.png").is_file()
    sky = reliability_timeline(NMEA / "skytraq-PX1172RH_DS.log")
    assert sky["rejected"] > 0 and sky["fixes"] > 0  # its broken lines are counted, not lost
    empty = tmp_path / "empty.nmea"
    empty.write_text("$GPGGA,garbage*00\n")
    with pytest.raises(HybridtrackError, match="no fix"):
        reliability_timeline(empty)


def test_other_topic_names_a_crashed_drive_and_two_roads_of_one_name(tmp_path):
    import dataclasses

    from hybridtrack.bags.recorder import BagSink, MessageRecorder
    from hybridtrack.errors import PluginError
    from hybridtrack.trackers import SteeringCommand

    theirs = dataclasses.replace(TOPICS, nmea="/sensing/gnss/nmea", wheel="/vehicle/status/velocity",
                                 imu="/sensing/imu", imu_rpy="/sensing/imu/rpy")
    rec = MessageRecorder([BagSink(tmp_path / "theirs")], theirs)
    simulate("straight", "pp-gps", 0, taps=[rec])
    found = replay(tmp_path / "theirs", ["pp-gps"])  # each input found by its type (GNSS: /gnss/fix by our name)
    assert found.inputs == {"wheel": "/vehicle/status/velocity (type)", "steering": "/vehicle/steering_cmd (name)",
                            "fix": "/gnss/fix (name)", "imu": "/sensing/imu (type)"}  # (/imu/rpy by name only)
    assert np.isfinite(found.traces["pp-gps"].steer[10:]).all() and found.rmse_steer_deg("pp-gps") < 0.01
    enu = replay(tmp_path / "theirs", ["pp-gps"], choose={"nmea": "/sensing/gnss/nmea"})  # the ENU Imu to the grid
    assert enu.inputs["imu"] == "/sensing/imu (type)" and enu.rmse_steer_deg("pp-gps") < 1e-6  # (6e-9 deg)
    assert replay(tmp_path / "theirs", ["pp-gps"], topics=theirs).rmse_steer_deg("pp-gps") == 0.0
    with pytest.raises(BagError, match=r"/sensing/imu \(nmea\) is sensor_msgs/msg/Imu"):
        replay(tmp_path / "theirs", ["pp-gps"], topics=dataclasses.replace(theirs, nmea="/sensing/imu"))
    navsat = replay(tmp_path / "theirs", ["pp-gps"], topics=theirs, choose={"fix": "/gnss/fix"})
    steer = np.asarray(navsat.traces["pp-gps"].steer)  # GNSS from sensor_msgs/NavSatFix when there is no NMEA
    assert np.isfinite(steer[10:]).all() and np.degrees(np.nanmax(np.abs(steer))) < 5.0

    class Crashes:  # drives 3 s, then raises
        name, needs, rate_hz = "crashes", frozenset(), 20.0

        def reset(self, steer=0.0):
            pass

        def command(self, obs):
            if obs.t > 3.0:
                raise KeyError("bug")
            return SteeringCommand(0.0, source="crashes")

    taps = recording(tmp_path, "straight", "crashes", 0)
    with pytest.raises(PluginError):
        simulate("straight", Crashes(), 0, taps=taps)
    kept = replay(taps[0].path, ["pp-gps"], scenario="straight")  # what was recorded up to the crash is kept
    assert 2.9 < kept.traces["pp-gps"].t[-1] < 3.1

    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "road.yaml").write_text((Path(__file__).parents[2] / "hybridtrack" / "maps" / "scenarios"
                                                      / "straight.yaml").read_text())
    paths = {recording(tmp_path, str(tmp_path / f / "road.yaml"), "pp-gps", 0)[0].path for f in ("a", "b")}
    assert len(paths) == 2  # one bag each, not one over the other

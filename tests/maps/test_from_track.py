"""maps from-track: a lane along a synthetic drive (a straight and an arc) recovers its curvature,
width and speed through the Lanelet2 file; an NMEA log and a bag give the same lane; the map's one
route needs no --route; a gap, a reversal, too few fixes and times that go back are refused."""

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lanelet2", reason="Lanelet2 maps need the maps extra (pip install 'hybridtrack[maps]')")

from hybridtrack.bags.track import from_track, read_track  # noqa: E402
from hybridtrack.errors import MapError  # noqa: E402
from hybridtrack.geo import utm_to_wgs84  # noqa: E402
from hybridtrack.maps.from_track import Track, TrackError, lane_from_track  # noqa: E402
from hybridtrack.maps.lanelet import export_osm, load_lanelet_map, route_hdmap  # noqa: E402
from hybridtrack.maps.scenario import load_scenario  # noqa: E402
from hybridtrack.sensors.nmea import format_gga  # noqa: E402

E0, N0 = 600_000.0, 3_950_000.0  # [m] UTM zone 52 (near 35.7 N, 128.1 E)
STRAIGHT, RADIUS, TURN = 100.0, 50.0, math.pi / 2  # [m], [m], [rad] left
SPEED = 10.0  # [m/s]
RATE = 10.0  # [Hz]


def _drive(noise: float = 0.02, seed: int = 0, length: float | None = None):
    """(t, x, y) of fixes along 100 m due east, then a left arc of 50 m radius through 90 deg, at 10
    m/s and 10 Hz, with ``noise`` [m] of white noise on each coordinate."""
    total = STRAIGHT + RADIUS * TURN if length is None else length
    s = np.arange(0.0, total, SPEED / RATE)
    on_arc = s > STRAIGHT
    phi = (s - STRAIGHT) / RADIUS
    x = np.where(on_arc, E0 + STRAIGHT + RADIUS * np.sin(phi), E0 + s)
    y = np.where(on_arc, N0 + RADIUS * (1.0 - np.cos(phi)), N0)
    rng = np.random.default_rng(seed)
    x, y = x + noise * rng.standard_normal(len(s)), y + noise * rng.standard_normal(len(s))
    return 36000.0 + s / SPEED, x, y


def _track(t, x, y, source="synthetic") -> Track:
    lat, lon = utm_to_wgs84(x, y, 52)
    return Track(source, np.asarray(t, float), np.asarray(lat, float), np.asarray(lon, float))


def _nmea_log(path: Path, t, x, y) -> Path:
    lat, lon = utm_to_wgs84(x, y, 52)
    path.write_text("\n".join(format_gga(tt % 86400.0, la, lo, 4, 0.7, 14) for tt, la, lo in zip(t, lat, lon,
                                                                                                   strict=True)) + "\n")
    return path


def _bag(path: Path, t, x, y, topics=("/gps/fix",)) -> Path:
    from hybridtrack.bags.messages import header, new, typestore
    from hybridtrack.bags.recorder import BagSink

    st = typestore()
    lat, lon = utm_to_wgs84(x, y, 52)
    sink = BagSink(path)
    sink.open(st)
    for topic in topics:
        sink.add(topic, "sensor_msgs/msg/NavSatFix")
    for tt, la, lo in zip(t, lat, lon, strict=True):
        msg = new(st, "sensor_msgs/msg/NavSatFix", header=header(st, tt, "gnss"),
                  status=new(st, "sensor_msgs/msg/NavSatStatus", status=2, service=1), latitude=la, longitude=lo)
        for topic in topics:
            sink.write(topic, round((tt + 0.1) * 1e9), st.serialize_cdr(msg, "sensor_msgs/msg/NavSatFix"))
    sink.close()
    return path


def _loaded(osm: Path):
    m = load_lanelet_map(osm)
    return route_hdmap(m, m.route(*m.single_route()))[0]


def test_the_lane_recovers_the_drives_curvature_width_and_speed(tmp_path):
    t, x, y = _drive()
    log = _nmea_log(tmp_path / "drive.nmea", t, x, y)
    lane, (first, last) = from_track(log, tmp_path / "lane.osm", width_m=3.2)
    s0, s1 = lane.first_fix_s, lane.last_fix_s
    assert s0 == pytest.approx(30.0)  # the lane runs on 30 m past each end
    assert s1 - s0 == pytest.approx((t[-1] - t[0]) * SPEED, abs=0.5)
    # the curvature's step from the straight into the arc (no clothoid) is smoothed over the cutoff: 14 cm
    assert lane.fixes == len(t) and lane.moved_rms_m < 0.07 and lane.moved_max_m < 0.2
    assert abs(lane.moved_max_at_m - s0 - STRAIGHT) < 20.0
    hd = _loaded(tmp_path / "lane.osm")
    assert hd.length == pytest.approx(s1 + 30.0, abs=0.5)
    s, kappa = hd.route.s, hd.route.kappa
    straight = (s > s0 + 10.0) & (s < s0 + STRAIGHT - 30.0)
    arc = (s > s0 + STRAIGHT + 30.0) & (s < s1 - 30.0)
    assert np.max(np.abs(kappa[straight])) < 1e-3
    assert np.mean(kappa[arc]) == pytest.approx(1.0 / RADIUS, rel=0.03)  # left: positive
    assert np.max(np.abs(kappa[s < s0 - 1.0])) < 1e-3  # before the first fix: the straight runs on
    assert np.mean(kappa[s > s1 + 1.0]) == pytest.approx(1.0 / RADIUS, rel=0.2)  # after the last: the arc
    assert np.allclose(hd.lane_width, 3.2, atol=0.01)
    assert np.allclose(hd.speed_limit, SPEED, rtol=0.01)  # as driven
    # the lanelets chain from the first to the last: the map's one route
    assert load_lanelet_map(tmp_path / "lane.osm").single_route() == (first, last)
    # the centre line within a few cm of the true path (its distance from the straight or the circle)
    on = (s > s0) & (s < s1)
    px, py = hd.route.x[on], hd.route.y[on]
    d = np.where(px < E0 + STRAIGHT, np.abs(py - N0), np.abs(np.hypot(px - E0 - STRAIGHT, py - N0 - RADIUS) - RADIUS))
    assert np.max(d) < 0.2 and np.sqrt(np.mean(d**2)) < 0.07


def test_a_bag_gives_the_lane_of_the_nmea_log(tmp_path):
    t, x, y = _drive()
    a = lane_from_track(read_track(_nmea_log(tmp_path / "drive.nmea", t, x, y)))
    b = lane_from_track(read_track(_bag(tmp_path / "bag", t, x, y)))
    assert b.fixes == a.fixes
    n = min(len(a.hdmap.route.s), len(b.hdmap.route.s))
    assert np.max(np.hypot(a.hdmap.route.x[:n] - b.hdmap.route.x[:n], a.hdmap.route.y[:n] - b.hdmap.route.y[:n])) < 0.01


def test_a_bag_with_two_fix_topics_needs_one_chosen(tmp_path):
    t, x, y = _drive(length=30.0)
    bag = _bag(tmp_path / "bag", t, x, y, topics=("/gps/fix", "/rtk/fix"))
    with pytest.raises(TrackError, match=r"2 sensor_msgs/msg/NavSatFix topics \(/gps/fix, /rtk/fix\)"):
        read_track(bag)
    assert read_track(bag, "/rtk/fix").source.endswith("topic /rtk/fix")
    with pytest.raises(TrackError, match="no topic /none"):
        read_track(bag, "/none")


def test_what_the_smoothing_moved_is_stated(tmp_path):
    from typer.testing import CliRunner

    from hybridtrack.cli.main import app

    t, x, y = _drive(noise=0.1)
    log = _nmea_log(tmp_path / "drive.nmea", t, x, y)
    res = CliRunner().invoke(app, ["maps", "from-track", str(log), "--out", str(tmp_path / "lane.osm")])
    assert res.exit_code == 0, res.output
    assert "smoothing (cutoff 40 m) moved the fixes by at most" in res.output
    assert "--route may be left out" in res.output
    lane = lane_from_track(read_track(log))
    assert 0.05 < lane.moved_rms_m < 0.15 and lane.moved_max_m > lane.moved_rms_m  # about the noise: 0.1 m
    lighter = lane_from_track(read_track(log), cutoff_m=10.0)
    assert lighter.moved_rms_m < lane.moved_rms_m


def test_the_route_may_be_left_out_where_the_map_has_one(tmp_path):
    from hybridtrack.cli.main import _map_scenario

    t, x, y = _drive(length=60.0)
    _, (first, last) = from_track(_nmea_log(tmp_path / "drive.nmea", t, x, y), tmp_path / "lane.osm")
    sc = _map_scenario(None, tmp_path / "lane.osm", None)
    assert sc.map_ref["route"] == [first, last]
    from typer.testing import CliRunner

    from hybridtrack.cli.main import app

    res = CliRunner().invoke(app, ["maps", "info", str(tmp_path / "lane.osm")])
    assert res.exit_code == 0 and f"its one route: {first}:{last}" in res.output
    assert sc.hdmap.length == pytest.approx(59.0 + 60.0, abs=0.5)  # the last fix at 59 m, 30 m on at either end
    # an exported scenario with lanes both ways has several routes: they are listed
    export_osm(load_scenario("straight"), tmp_path / "straight.osm")
    with pytest.raises(MapError, match="more than one route .* without a predecessor: .*give --route"):
        _map_scenario(None, tmp_path / "straight.osm", None)


def test_a_gap_is_refused_with_where(tmp_path):
    t, x, y = _drive()
    keep = (t - t[0] < 3.0) | (t - t[0] > 6.0)
    log = _nmea_log(tmp_path / "gap.nmea", t[keep], x[keep], y[keep])
    with pytest.raises(TrackError, match=r"gap.nmea: a gap of 3.20 s without a fix before fix 30 \(t = 6.10 s"):
        from_track(log, tmp_path / "lane.osm")
    x2 = x.copy()
    x2[40:] += 60.0  # the fixes jump 60 m ahead
    with pytest.raises(TrackError, match=r"a gap of 6\d.\d m from the fix before to fix 40"):
        lane_from_track(_track(t, x2, y))
    x3 = x.copy()
    x3[40] += 10.0  # one fix 10 m off: 100 m/s
    with pytest.raises(TrackError, match="a jump of .* to fix 40 .*faster than 70 m/s"):
        lane_from_track(_track(t, x3, y))


def test_a_reversal_is_refused_with_where():
    t = 36000.0 + np.arange(0.0, 8.0, 0.1)
    x = E0 + np.where(t - t[0] < 4.0, 5.0 * (t - t[0]), 20.0 - 5.0 * (t - t[0] - 4.0))  # east, then back west
    with pytest.raises(TrackError, match=r"turns back on itself at fix \d+ \(t = (3.9|4.\d)\d s.*turns by 180 deg"):
        lane_from_track(_track(t, x, np.full_like(t, N0)))


def test_too_few_fixes_or_times_going_back_are_refused(tmp_path):
    t, x, y = _drive(length=20.0)
    with pytest.raises(TrackError, match="1 fix with a position; a lane needs at least two"):
        lane_from_track(_track(t[:1], x[:1], y[:1]))
    log = tmp_path / "nofix.nmea"
    log.write_text(format_gga(36000.0, None, None, 0, 99.9, 0) + "\n")
    with pytest.raises(TrackError, match="nofix.nmea: 0 fixes with a position"):
        from_track(log, tmp_path / "lane.osm")
    t2 = t.copy()
    t2[5] = t2[3]
    with pytest.raises(TrackError, match=r"the time does not increase at fix 5"):
        lane_from_track(_track(t2, x, y))
    with pytest.raises(TrackError, match="does not leave a circle of 1 m"):
        lane_from_track(_track(t[:5], np.full(5, E0), np.full(5, N0)))
    with pytest.raises(TrackError, match="no such file"):
        read_track(tmp_path / "none.nmea")
    with pytest.raises(TrackError, match="--width"):
        lane_from_track(_track(t, x, y), width_m=0.0)


def test_a_standing_car_and_fixes_without_a_position_are_counted(tmp_path):
    t, x, y = _drive(length=40.0, noise=0.0)
    t = np.concatenate([t, t[-1] + 0.1 * np.arange(1, 31)])  # 3 s standing at the end, 3 cm jitter
    rng = np.random.default_rng(1)
    x = np.concatenate([x, x[-1] + 0.03 * rng.standard_normal(30)])
    y = np.concatenate([y, y[-1] + 0.03 * rng.standard_normal(30)])
    lat, lon = utm_to_wgs84(x, y, 52)
    lines = [format_gga(tt % 86400.0, la, lo, 4, 0.7, 14) for tt, la, lo in zip(t, lat, lon, strict=True)]
    lines.insert(10, format_gga(t[9] + 0.05, None, None, 0, 99.9, 0))
    lines.insert(20, "$GPGGA,garbage*00")
    log = tmp_path / "stand.nmea"
    log.write_text("\n".join(lines) + "\n")
    lane = lane_from_track(read_track(log))
    assert lane.skipped["fixes without a position (GGA quality 0)"] == 1
    assert any(k.startswith("NMEA lines rejected") for k in lane.skipped)
    assert lane.skipped["fixes within 1 m of the last one kept (no closer vertex needed)"] >= 30

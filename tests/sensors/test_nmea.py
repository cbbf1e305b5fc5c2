import datetime as dt
import json

import pytest

from hybridtrack.errors import NmeaError
from hybridtrack.sensors.nmea import NmeaReader, fix_from_gga, format_gga, format_rmc, parse_sentence

GOOD_RTK = format_gga(3 * 3600 + 12.3, 35.7012345678, 128.4512345678, 4, 0.8, 14)
FLOAT = format_gga(100.0, 35.70, 128.45, 5, 0.9, 12)
NO_FIX = format_gga(100.0, None, None, 0, 99.9, 0)
HIGH_HDOP = format_gga(100.0, 35.70, 128.45, 4, 4.5, 6)


def test_written_sentences_parse_back_exactly():
    fix = fix_from_gga(parse_sentence(GOOD_RTK))
    assert fix.quality == 4 and fix.hdop == 0.8 and fix.satellites == 14
    assert fix.lat == pytest.approx(35.7012345678, abs=1e-9)
    assert fix.lon == pytest.approx(128.4512345678, abs=1e-9)
    assert fix.time_of_day == pytest.approx(3 * 3600 + 12.3)


@pytest.mark.parametrize(("line", "quality", "hdop", "has_pos"),
                         [(GOOD_RTK, 4, 0.8, True), (FLOAT, 5, 0.9, True), (NO_FIX, 0, 99.9, False),
                          (HIGH_HDOP, 4, 4.5, True)])
def test_fix_quality_and_hdop(line, quality, hdop, has_pos):
    fix = fix_from_gga(parse_sentence(line))
    assert (fix.quality, fix.hdop, fix.has_position) == (quality, hdop, has_pos)


def test_southern_western_hemispheres():
    fix = fix_from_gga(parse_sentence(format_gga(0.0, -33.5, -70.25, 1, 1.0, 8)))
    assert fix.lat == pytest.approx(-33.5) and fix.lon == pytest.approx(-70.25)


def test_bad_checksum_truncated_and_garbage_are_typed_errors():
    bad = GOOD_RTK[:-2] + ("00" if GOOD_RTK[-2:] != "00" else "11")
    with pytest.raises(NmeaError, match="checksum"):
        parse_sentence(bad)
    with pytest.raises(NmeaError, match="checksum"):  # truncated: the checksum is gone
        parse_sentence(GOOD_RTK[:40])
    with pytest.raises(NmeaError, match="no leading"):
        parse_sentence("hello")


def test_reader_counts_and_skips_bad_lines_and_merges_rmc():
    rmc = format_rmc(3 * 3600 + 12.3, dt.date(2021, 6, 1), 35.7012345678, 128.4512345678, 10.0, 45.0, True)
    reader = NmeaReader()
    lines = ["# comment", GOOD_RTK[:-2] + "00", "garbage", GOOD_RTK, rmc, "$GPGSA,A,3,,,,,,,,,,,,,1.7,0.8,1.6*3B"]
    fixes = reader.read_lines(lines)
    assert len(fixes) == 1
    assert reader.rejected == 2 and reader.accepted == 2 and reader.ignored == 1
    assert fixes[0].speed == pytest.approx(10.0, rel=1e-3) and fixes[0].course == pytest.approx(45.0)
    assert fixes[0].date == dt.date(2021, 6, 1)
    void = format_rmc(3 * 3600 + 12.3, dt.date(2021, 6, 1), None, None, 10.0, 45.0, False)
    reader = NmeaReader()
    fix = reader.feed(GOOD_RTK)
    assert reader.feed(void) is None and reader.with_rmc(fix).course is None  # a void RMC: no velocity
    reader.feed(rmc)
    assert reader.with_rmc(fix).course == pytest.approx(45.0) and reader.with_rmc(None) is None


def _gpsd_expectations(chk_path):
    """(GGA line, expected lat, lon, hdop, gpsd status) from GPSD's own decoding of the log."""
    lines = chk_path.read_text().splitlines()
    out = []
    for i, line in enumerate(lines):
        if not (line.startswith("$") and line[3:6] == "GGA"):
            continue
        tpv = sky = None
        for nxt in lines[i + 1:]:
            if nxt.startswith("$") and nxt[3:6] == "GGA":
                break
            if nxt.startswith("{"):
                obj = json.loads(nxt)
                if obj["class"] == "TPV" and tpv is None and "lat" in obj:
                    tpv = obj
                if obj["class"] == "SKY" and sky is None and "hdop" in obj:
                    sky = obj
        if tpv is not None and sky is not None:
            out.append((line, tpv["lat"], tpv["lon"], sky["hdop"], tpv["status"]))
    return out


# GPSD's status: 1 GPS, 2 DGPS, 3 RTK fixed, 4 RTK float
GPSD_STATUS = {1: 1, 2: 2, 4: 3, 5: 4}


@pytest.mark.parametrize("log", ["nmea-rtk.log", "skytraq-PX1172RH_DS.log"])
def test_real_receiver_logs_decode_as_gpsd_does(shared_data, log):
    cases = _gpsd_expectations(shared_data / "nmea" / f"{log}.chk")
    assert len(cases) >= 5
    for line, lat, lon, hdop, status in cases:
        fix = fix_from_gga(parse_sentence(line))
        assert fix.lat == pytest.approx(lat, abs=2e-9)
        assert fix.lon == pytest.approx(lon, abs=2e-9)
        assert fix.hdop == pytest.approx(hdop)
        assert GPSD_STATUS[fix.quality] == status


def test_real_rtk_log_turns_from_dgps_into_rtk_fixed(shared_data):
    reader = NmeaReader()
    with open(shared_data / "nmea" / "nmea-rtk.log") as f:
        fixes = reader.read_lines(f)
    assert reader.rejected == 0
    qualities = [f.quality for f in fixes]
    assert qualities[0] == 2 and qualities[-1] == 4 and set(qualities) == {2, 4}
    assert all(f.speed is not None for f in fixes)  # every GGA got its RMC


def test_real_skytraq_log_keeps_going_past_vendor_sentences(shared_data):
    reader = NmeaReader()
    with open(shared_data / "nmea" / "skytraq-PX1172RH_DS.log") as f:
        fixes = reader.read_lines(f)
    assert len(fixes) == 9 and {f.quality for f in fixes} == {5}
    assert reader.ignored > 0  # PSTI, GNTHS, GSA ... are counted, not fatal

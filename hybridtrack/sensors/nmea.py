"""NMEA 0183: writing GGA/RMC sentences and reading them back with pynmea2.

Simulation and a real receiver take the same path: the simulated receiver writes text, and
``NmeaReader`` parses text, whether it came from the simulator or from a log file.

The reader keeps NMEA's own units and frame: latitude and longitude in degrees, and the RMC course
over ground in degrees clockwise from true north, as the sentence says. It does not know the map,
so it cannot turn a course into the map's grid; whoever uses the course does that once, with the
meridian convergence at the fix (``geo.course_to_grid_yaw``, as dead reckoning's Doppler aid does).
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass, field

import pynmea2

from hybridtrack.errors import NmeaError, NmeaUnsupportedError
from hybridtrack.units import knots_to_mps, mps_to_knots

# GGA fix quality (SPEC section 3)
QUALITY_NONE, QUALITY_GPS, QUALITY_DGPS, QUALITY_RTK_FIXED, QUALITY_RTK_FLOAT = 0, 1, 2, 4, 5


@dataclass(frozen=True)
class GnssFix:
    """One GGA epoch (merged with the RMC of the same epoch when there is one)."""

    time_of_day: float  # [s] UTC seconds since midnight, from the sentence
    lat: float | None  # [deg], None without a fix
    lon: float | None  # [deg]
    quality: int  # GGA fix quality
    hdop: float  # [-], 99.9 when unknown
    satellites: int
    speed: float | None = None  # [m/s] over ground, from RMC
    course: float | None = None  # [deg] clockwise from TRUE north, from RMC (geo.course_to_grid_yaw: to the grid)
    date: dt.date | None = None  # from RMC
    stamp: float | None = None  # [s] the receiving clock's time of the measurement (simulation time)
    utm: tuple[float, float] | None = None  # [m] antenna position in UTM, when the receiver side converted it

    @property
    def has_position(self) -> bool:
        return self.lat is not None and self.lon is not None and self.quality != QUALITY_NONE


def _deg_to_nmea(value: float, is_lat: bool) -> tuple[str, str]:
    hemi = ("N" if value >= 0 else "S") if is_lat else ("E" if value >= 0 else "W")
    a = abs(value)
    d = int(a)
    minutes = (a - d) * 60.0
    if minutes >= 59.99999999995:  # rounding would print 60.00000000
        d, minutes = d + 1, 0.0
    width = 2 if is_lat else 3
    return f"{d:0{width}d}{minutes:011.8f}", hemi


def _nmea_time(time_of_day: float) -> str:
    t = round(time_of_day, 2) % 86400.0
    h, rem = divmod(t, 3600.0)
    m, s = divmod(rem, 60.0)
    return f"{int(h):02d}{int(m):02d}{s:05.2f}"


def format_gga(time_of_day: float, lat: float | None, lon: float | None, quality: int, hdop: float,
               satellites: int, altitude: float = 50.0, talker: str = "GN") -> str:
    """A GGA sentence with checksum (8 decimals of arc minutes: ~0.02 mm)."""
    if lat is None or lon is None or quality == QUALITY_NONE:
        la = lah = lo = loh = ""
        quality = QUALITY_NONE
    else:
        la, lah = _deg_to_nmea(lat, True)
        lo, loh = _deg_to_nmea(lon, False)
    fields = (_nmea_time(time_of_day), la, lah, lo, loh, str(quality), f"{satellites:02d}", f"{hdop:.1f}",
              f"{altitude:.3f}", "M", "20.000", "M", "", "")
    return str(pynmea2.GGA(talker, "GGA", fields))


def format_rmc(time_of_day: float, date: dt.date, lat: float | None, lon: float | None, speed: float,
               course: float, valid: bool, talker: str = "GN") -> str:
    """An RMC sentence with checksum: speed [m/s] -> knots, course [deg] clockwise from true north
    (NMEA's; the caller turns a grid yaw into it: ``geo.grid_yaw_to_course``)."""
    if lat is None or lon is None or not valid:
        la = lah = lo = loh = ""
        valid = False
    else:
        la, lah = _deg_to_nmea(lat, True)
        lo, loh = _deg_to_nmea(lon, False)
    fields = (_nmea_time(time_of_day), "A" if valid else "V", la, lah, lo, loh, f"{mps_to_knots(speed):.3f}",
              f"{course:.2f}", date.strftime("%d%m%y"), "", "")
    return str(pynmea2.RMC(talker, "RMC", fields))


def parse_sentence(line: str) -> pynmea2.NMEASentence:
    """Parse one line strictly: a checksum is required and must match. Raises NmeaError."""
    text = line.strip()
    if not text.startswith("$"):
        raise NmeaError(f"not an NMEA sentence (no leading '$'): {text[:40]!r}")
    try:
        return pynmea2.parse(text, check=True)
    except pynmea2.ChecksumError as exc:
        raise NmeaError(f"NMEA checksum failed: {exc.args[0]} in {text[:60]!r}") from exc
    except pynmea2.SentenceTypeError as exc:
        raise NmeaUnsupportedError(f"unsupported NMEA sentence type in {text[:60]!r}") from exc
    except pynmea2.ParseError as exc:
        raise NmeaError(f"malformed NMEA sentence: {exc.args[0]} in {text[:60]!r}") from exc


def _tod(t: dt.time | None) -> float:
    if t is None:
        raise NmeaError("sentence has no time stamp")
    return t.hour * 3600.0 + t.minute * 60.0 + t.second + t.microsecond * 1e-6


def fix_from_gga(msg) -> GnssFix:
    """A GnssFix from a parsed GGA; raises NmeaError if a required field is missing or bad."""
    try:
        quality = int(msg.gps_qual) if msg.gps_qual not in (None, "") else None
        hdop = float(msg.horizontal_dil) if msg.horizontal_dil not in (None, "") else 99.9
        sats = int(msg.num_sats) if msg.num_sats not in (None, "") else 0
    except (AttributeError, ValueError, TypeError, IndexError) as exc:
        raise NmeaError(f"GGA with a malformed field: {exc}") from exc
    if quality is None:
        raise NmeaError("GGA without a fix quality (truncated sentence?)")
    # (the XOR checksum lets an even run of one digit through: the fields are range-checked too)
    if not 0 <= quality <= 9:
        raise NmeaError(f"GGA fix quality out of range: {quality}")
    if not (math.isfinite(hdop) and 0.0 <= hdop <= 99.99):
        raise NmeaError(f"GGA HDOP out of range: {hdop}")
    if not 0 <= sats <= 999:
        raise NmeaError(f"GGA satellite count out of range: {sats}")
    lat = lon = None
    if quality != QUALITY_NONE:
        try:
            if not msg.lat or not msg.lon:
                raise NmeaError(f"GGA with fix quality {quality} but no position")
            lat, lon = float(msg.latitude), float(msg.longitude)
        except (AttributeError, ValueError, TypeError, IndexError) as exc:
            raise NmeaError(f"GGA with a malformed position: {exc}") from exc
        if not (math.isfinite(lat) and math.isfinite(lon) and abs(lat) <= 90 and abs(lon) <= 180):
            raise NmeaError(f"GGA position out of range: {lat}, {lon}")
    try:
        tod = _tod(msg.timestamp)
    except (AttributeError, ValueError, TypeError) as exc:
        raise NmeaError(f"GGA with a malformed time: {exc}") from exc
    return GnssFix(time_of_day=tod, lat=lat, lon=lon, quality=quality, hdop=hdop, satellites=sats)


@dataclass
class NmeaReader:
    """Reads NMEA text line by line and yields one GnssFix per GGA epoch.

    Malformed, truncated or checksum-failing lines are counted in ``rejected`` (with the last
    reason in ``last_error``) and skipped; they never raise. Sentences other than GGA and RMC are
    counted in ``ignored``. An RMC of the same epoch adds speed, course and date to the fix.

    Examples
    --------
    >>> reader = NmeaReader()
    >>> fix = reader.feed("$GNGGA,132819.60,4134.49795459,N,09345.03431408,W,2,10,0.9,278.161,M,-31.442,M,"
    ...                   "6.6,0133*6A", stamp=0.0)
    >>> fix.quality, round(fix.lat, 6), fix.hdop
    (2, 41.574966, 0.9)
    >>> reader.feed("$GNGGA,132819.60,4134.4979*00"), reader.rejected  # a broken line is counted, not raised
    (None, 1)
    """

    accepted: int = 0
    rejected: int = 0
    ignored: int = 0
    last_error: str | None = None
    _rmc: dict = field(default_factory=dict)

    def feed(self, line: str, stamp: float | None = None) -> GnssFix | None:
        text = line.strip()
        if not text or text.startswith("#"):
            return None
        try:
            msg = parse_sentence(text)
            kind = getattr(msg, "sentence_type", "")
            if kind == "GGA":
                fix = fix_from_gga(msg)
            elif kind == "RMC":
                self._read_rmc(msg)
                self.accepted += 1
                return None
            else:
                self.ignored += 1
                return None
        except NmeaUnsupportedError:
            self.ignored += 1
            return None
        except NmeaError as exc:
            self.rejected += 1
            self.last_error = str(exc)
            return None
        self.accepted += 1
        rmc = self._rmc.get(round(fix.time_of_day, 2))
        if rmc is not None:
            fix = GnssFix(**{**fix.__dict__, **rmc})
        if stamp is not None:
            fix = GnssFix(**{**fix.__dict__, "stamp": stamp})
        return fix

    def _read_rmc(self, msg) -> None:
        try:
            tod = _tod(msg.timestamp)
            speed = knots_to_mps(float(msg.spd_over_grnd)) if msg.spd_over_grnd not in (None, "") else None
            course = float(msg.true_course) if msg.true_course not in (None, "") else None
            if msg.status != "A":  # void: no fix, so no velocity either
                speed = course = None
            date = msg.datestamp or None  # (pynmea2 parses the date at every access)
        except (AttributeError, ValueError, TypeError) as exc:
            raise NmeaError(f"RMC with a malformed field: {exc}") from exc
        self._rmc = {round(tod, 2): {"speed": speed, "course": course, "date": date}}

    def with_rmc(self, fix: GnssFix | None) -> GnssFix | None:
        """``fix`` with the speed, course and date of the RMC of its epoch, once that has been read
        (receivers send it after the GGA); the fix as it is otherwise."""
        if fix is None or fix.speed is not None or fix.course is not None:
            return fix
        rmc = self._rmc.get(round(fix.time_of_day, 2))
        return fix if rmc is None else GnssFix(**{**fix.__dict__, **rmc})

    def read_lines(self, lines) -> list[GnssFix]:
        """All fixes of an iterable of lines (e.g. an open log file), GGA order kept.

        An RMC that follows its GGA (as most receivers send them) is merged back into that fix.
        """
        fixes: list[GnssFix] = []
        for line in lines:
            fix = self.feed(line)
            if fix is not None:
                fixes.append(fix)
            elif fixes and self._rmc and round(fixes[-1].time_of_day, 2) in self._rmc and fixes[-1].speed is None:
                fixes[-1] = GnssFix(**{**fixes[-1].__dict__, **self._rmc[round(fixes[-1].time_of_day, 2)]})
        return fixes

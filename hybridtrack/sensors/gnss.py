"""Simulated RTK GNSS receiver (Synerex MRP-2000 class) that speaks NMEA 0183, and the lever arm.

The receiver writes GGA and RMC text at 10 Hz; the vehicle side reads it back with
``NmeaReader`` (pynmea2), exactly as it would read a real receiver.

Error model (SPEC section 3, paper Table 1):
- RTK fixed: white noise with CEP = 0.010 m + 1 ppm of the baseline (CEP = 1.1774 sigma).
- Degraded zone (tunnel, hillside): the zone's fix quality and HDOP; the position error walks
  away at the zone's drift speed in a slowly turning direction, or the output freezes.
- After a zone: RTK float (quality 5) while the error decays; RTK fixed returns only after a
  seeded 10-60 s.
- Velocity (RMC speed and course), where the caller gives the antenna's ground velocity and a
  generator for it: the Doppler solution, white noise of ``velocity_sigma`` per axis times HDOP
  over nominal, whatever the RTK state (it needs no carrier-phase fix); frozen with the position.
  Without them RMC carries the body's speed and yaw, exactly.

North (SPEC section 13). The simulator's velocity and yaw are in the UTM grid (yaw from grid
east); RMC's course over ground is clockwise from TRUE north, as a real receiver writes it (it
turns its ECEF velocity into the local east-north-up frame of its own solution). So the course
written is ``grid_yaw_to_course(yaw_grid, gamma)`` = 90 deg - (yaw_grid - gamma), with gamma the
meridian convergence at the reported position in the scenario's zone. A car driving grid north
(yaw_grid = 90 deg) has the course gamma: at the DGIST campus (gamma = -0.32 deg, true north
leans 0.32 deg to grid east there) it reports 359.68 deg, not 0, as the geodesic azimuth of that
motion is. ``geo.ConvergenceGrid`` gives gamma from the UTM position, at 1.5 us instead of pyproj's
65 us (inverse projection and ``get_factors``), and as exact (1e-9 rad).
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass

import numpy as np

from hybridtrack.geo import ConvergenceGrid, grid_yaw_to_course, utm_to_wgs84
from hybridtrack.maps.scenario import GnssZone
from hybridtrack.sensors.nmea import (
    QUALITY_NONE,
    QUALITY_RTK_FIXED,
    QUALITY_RTK_FLOAT,
    GnssFix,
    format_gga,
    format_rmc,
)

CEP_PER_SIGMA = 1.1774  # CEP of a circular 2-D Gaussian, in units of the per-axis sigma
SIM_EPOCH = dt.datetime(2021, 6, 1, 3, 0, 0, tzinfo=dt.UTC)  # UTC at simulation time 0


@dataclass(frozen=True)
class GnssConfig:
    rate_hz: float = 10.0  # [Hz]
    latency: float = 0.05  # [s] measurement to arrival at the control computer
    rtk_cep: float = 0.010  # [m]
    rtk_ppm: float = 1.0  # [1e-6] of the baseline
    baseline_km: float = 5.0  # [km] to the correction base station
    float_sigma: float = 0.25  # [m] per axis, RTK float
    degraded_sigma: float = 0.8  # [m] per axis, on top of the drift inside a zone
    hdop_nominal: float = 0.8  # [-]
    recovery_decay: float = 4.0  # [s] time constant of the error after a zone
    rtk_recovery_min: float = 10.0  # [s] paper Table 1
    rtk_recovery_max: float = 60.0  # [s]
    satellites_nominal: int = 14
    corrupt: float = 0.0  # probability that a sentence arrives damaged (a character changed: checksum fails)
    velocity_sigma: float = 0.05  # [m/s] per axis, Doppler velocity at nominal HDOP (u-blox ZED-F9P: 0.05 m/s)

    @property
    def rtk_sigma(self) -> float:
        return (self.rtk_cep + self.rtk_ppm * 1e-6 * self.baseline_km * 1e3) / CEP_PER_SIGMA


class SimulatedGnss:
    """Produces NMEA lines for the true antenna position, with the error model above."""

    def __init__(self, config: GnssConfig, rng: np.random.Generator, utm_zone: int,
                 rng_velocity: np.random.Generator | None = None):
        self.config = config
        self.rng = rng
        self.rng_velocity = rng_velocity  # the Doppler velocity's noise (a stream of its own)
        self.zone_number = utm_zone
        self.convergence = ConvergenceGrid(utm_zone)  # grid -> true north for the RMC course
        self._bias = np.zeros(2)
        self._direction = rng.uniform(-math.pi, math.pi)
        self._in_zone: GnssZone | None = None
        self._rtk_at: float | None = None  # when RTK fixed returns after a zone
        self._frozen: tuple[float, ...] | None = None  # (x, y, speed, grid heading) held while the output is frozen
        self.quality = QUALITY_RTK_FIXED
        self.hdop = config.hdop_nominal

    def _step_error(self, t: float, dt_: float, zone: GnssZone | None) -> np.ndarray:
        c, rng = self.config, self.rng
        if zone is not None:
            self._in_zone = zone
            self._rtk_at = None
            self._direction += rng.normal(0.0, 0.3 * math.sqrt(dt_))
            step = zone.drift * dt_ * np.array([math.cos(self._direction), math.sin(self._direction)])
            self._bias = self._bias + step
            self.quality = zone.quality
            self.hdop = max(zone.hdop + rng.normal(0.0, 0.2), 0.5)
            return self._bias + rng.normal(0.0, c.degraded_sigma, 2)
        if self._in_zone is not None:  # just left a zone: float, then RTK after 10-60 s
            self._in_zone = None
            self._frozen = None
            self._rtk_at = t + rng.uniform(c.rtk_recovery_min, c.rtk_recovery_max)
        if self._rtk_at is not None and t < self._rtk_at:
            self._bias = self._bias * math.exp(-dt_ / c.recovery_decay)
            self.quality = QUALITY_RTK_FLOAT
            self.hdop = c.hdop_nominal * 1.3 + abs(rng.normal(0.0, 0.05))
            return self._bias + rng.normal(0.0, c.float_sigma, 2)
        self._rtk_at = None
        self._bias = np.zeros(2)
        self.quality = QUALITY_RTK_FIXED
        self.hdop = c.hdop_nominal + abs(rng.normal(0.0, 0.05))
        return rng.normal(0.0, c.rtk_sigma, 2)

    def measure(self, t: float, x: float, y: float, speed: float, yaw: float,
                zone: GnssZone | None, tamper=None, velocity: tuple[float, float] | None = None) -> list[str]:
        """GGA and RMC lines for the antenna at (x, y) UTM at time t [s], ``yaw`` [rad] from grid
        east. ``tamper``: what the active faults do to this epoch (faults/inject.py GnssTamper), or
        None. ``velocity``: the antenna's ground velocity (grid east, grid north) [m/s], for the
        Doppler speed and course of RMC. The course is written from true north, turned by the
        meridian convergence at the position reported (a receiver's own solution)."""
        err = self._step_error(t, 1.0 / self.config.rate_hz, zone)
        quality, hdop = self.quality, self.hdop
        if tamper is not None:
            err = err + tamper.offset
            if tamper.float_quality and quality == QUALITY_RTK_FIXED:
                quality = QUALITY_RTK_FLOAT
            if tamper.hdop is not None:
                hdop = max(hdop, tamper.hdop)
        heading = yaw  # [rad] the velocity's direction from grid east
        if velocity is not None and self.rng_velocity is not None:  # the Doppler solution
            sigma = self.config.velocity_sigma * hdop / self.config.hdop_nominal
            ve, vn = np.asarray(velocity, dtype=float) + self.rng_velocity.normal(0.0, sigma, 2)
            speed = math.hypot(ve, vn)
            heading = math.atan2(vn, ve)
        if (zone is not None and zone.freeze) or (tamper is not None and tamper.freeze):
            if self._frozen is None:
                self._frozen = (x + err[0], y + err[1], speed, heading)
            mx, my, speed, heading = self._frozen
        else:
            self._frozen = None  # nothing freezes the output now: the next freeze starts afresh
            mx, my = x + err[0], y + err[1]
        course = grid_yaw_to_course(heading, self.convergence(mx, my))  # [deg] from true north
        when = SIM_EPOCH + dt.timedelta(seconds=t)
        tod = when.hour * 3600 + when.minute * 60 + when.second + when.microsecond * 1e-6
        if quality == QUALITY_NONE:
            lat = lon = None
        else:
            lat, lon = utm_to_wgs84(mx, my, self.zone_number)
        sats = self.config.satellites_nominal if zone is None else 5
        gga = format_gga(tod, lat, lon, quality, hdop, sats)
        rmc = format_rmc(tod, when.date(), lat, lon, max(speed, 0.0), course, lat is not None)
        return [self._damage(line) for line in (gga, rmc)]

    def _damage(self, line: str) -> str:
        """With probability ``corrupt``, one character of the sentence body is changed (line noise)."""
        if self.config.corrupt <= 0.0 or self.rng.random() >= self.config.corrupt:
            return line
        k = int(self.rng.integers(1, line.index("*")))
        return line[:k] + ("#" if line[k] != "#" else "%") + line[k + 1 :]


def sim_time_of(fix: GnssFix) -> float:
    """The simulation time of a fix written by SimulatedGnss (from its UTC time of day)."""
    epoch_tod = SIM_EPOCH.hour * 3600 + SIM_EPOCH.minute * 60 + SIM_EPOCH.second
    return (fix.time_of_day - epoch_tod) % 86400.0




def antenna_to_rear_axle(x: float, y: float, yaw: float, lever_x: float, lever_y: float = 0.0):
    """Remove the antenna's lever arm (vehicle frame, from the rear axle) using the yaw."""
    c, s = math.cos(yaw), math.sin(yaw)
    return x - (c * lever_x - s * lever_y), y - (s * lever_x + c * lever_y)


def rear_axle_to_antenna(x: float, y: float, yaw: float, lever_x: float, lever_y: float = 0.0):
    c, s = math.cos(yaw), math.sin(yaw)
    return x + (c * lever_x - s * lever_y), y + (s * lever_x + c * lever_y)

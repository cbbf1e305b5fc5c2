"""Sensors, simulated and real through their standard messages: GNSS (NMEA 0183), IMU, camera."""

from hybridtrack.sensors.imu import ImuSample
from hybridtrack.sensors.nmea import GnssFix, NmeaReader

__all__ = ["GnssFix", "ImuSample", "NmeaReader"]

"""Sensors, simulated and real through their standard messages: GNSS (NMEA 0183), IMU, camera."""

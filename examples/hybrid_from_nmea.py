"""The hybrid observer outside the simulator, fed by the NMEA lines of a real receiver's log and lane
label images (drawn from the map here; in your car, your network's), on an HD map (a straight road
east from 20 m behind the first fix). Usage: python examples/hybrid_from_nmea.py NMEA_LOG"""

import sys
from dataclasses import replace
from pathlib import Path

from hybridtrack.geo import fix_to_utm, utm_zone_of
from hybridtrack.lanes import LaneProcessor
from hybridtrack.maps import build_scenario
from hybridtrack.observer import Hybrid
from hybridtrack.sensors import ImuSample, NmeaReader
from hybridtrack.sensors.camera import CameraModel
from hybridtrack.sensors.oracle import OracleSegmenter
from hybridtrack.trackers import Observation
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as car

log = Path(sys.argv[1]) if len(sys.argv) > 1 else sys.exit(__doc__)  # e.g. ../shared/data/nmea/nmea-rtk.log
reader = NmeaReader()
fixes = [fix for line in log.read_text().splitlines() if (fix := reader.feed(line)) is not None and fix.has_position]
first, zone = fixes[0], utm_zone_of(fixes[0].lon)
origin, lanes = {"lat": first.lat, "lon": first.lon - 20 / 83_000, "heading_deg": 0, "utm_zone": zone}, {
    "width": 3.5, "same_direction": 1, "opposing": 1, "ego": 1}
road = build_scenario({"name": "log", "origin": origin, "lanes": lanes, "road": [{"type": "straight", "length": 120}],
                       "speed": [{"from": 0, "kmh": 10}]})
hybrid, camera = Hybrid(car, road.hdmap), CameraModel.from_vehicle(car)
lanes, images = LaneProcessor(camera), OracleSegmenter(camera, road.hdmap)
choices = {}
for fix in fixes:
    t = fix.time_of_day - first.time_of_day  # [s] the receiver's clock is this loop's clock
    x, y = fix_to_utm(fix, zone)
    x -= car.gnss_x  # the rear axle, behind the antenna; heading east (yaw 0)
    at = road.hdmap.project(x, y)
    labels = images.render(t, x, y, 0.0, at.s, at.lateral).labels  # the label image the camera would give
    cmd = hybrid.command(Observation(t=t, speed=0.0, gnss=replace(fix, stamp=t), imu=ImuSample(t, 0.0, 0.0),
                                     lanes=lanes.process(labels, t)))
    why = f"{cmd.source} ({cmd.reason}, GGA quality {fix.quality})"
    choices[why] = choices.get(why, 0) + 1
print(f"{len(fixes)} fixes, {reader.rejected} lines rejected; the observer chose:", *choices.items(), sep="\n  ")

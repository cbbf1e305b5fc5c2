"""Pure pursuit and Stanley from hybridtrack on a hand-made path, in a plain kinematic loop.

    python examples/track_a_path.py
"""

import math

import numpy as np

from hybridtrack.trackers import PurePursuit, Stanley
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020 as car

s = np.arange(0.0, 150.0, 0.5)
path = np.column_stack([s, 3.0 * np.sin(s / 25.0)])  # S-bends of 210 m radius [m], in any frame you like
v, dt = 8.0, 0.05  # [m/s], [s]: your loop's speed and period

for tracker in (PurePursuit(car), Stanley(car)):
    x, y, yaw = 0.0, -0.5, 0.0  # the rear axle starts 0.5 m right of the path
    worst = 0.0
    for _ in range(int(120.0 / (v * dt))):
        cmd = tracker.steer(path, (x, y, yaw), v, dt)
        # a kinematic bicycle on the rear axle: your vehicle, CARLA or a ROS node goes here
        x += v * math.cos(yaw) * dt
        y += v * math.sin(yaw) * dt
        yaw += v / car.wheelbase * math.tan(cmd.steer) * dt
        worst = max(worst, float(np.min(np.hypot(path[:, 0] - x, path[:, 1] - y))))
    print(f"{tracker.name}: largest distance to the path {worst:.2f} m, last steering {cmd.steer:+.4f} rad")

"""Trackers: the common interface, the algorithms, the paper's three trackers, the reference
driver, and the registry that finds any of them by name (SPEC section 11).

>>> from hybridtrack.trackers import PurePursuit, Stanley
>>> import numpy as np
>>> path = np.column_stack([np.arange(0.0, 40.0), np.zeros(40)])
>>> PurePursuit().steer(path, (0.0, -0.5, 0.0), 8.0).steer > 0.0  # the path is to the left
True
"""

from hybridtrack.trackers.base import Observation, SteeringCommand, Tracker
from hybridtrack.trackers.localization import DeadReckoning, DeadReckoningParams, LocalizationParams
from hybridtrack.trackers.pure_pursuit import (
    PP_GPS,
    PP_VISION,
    PurePursuit,
    PurePursuitGps,
    PurePursuitParams,
    PurePursuitVision,
)
from hybridtrack.trackers.reference import ReferenceDriver, ReferenceDriverParams
from hybridtrack.trackers.registry import make_tracker, register, tracker_names
from hybridtrack.trackers.stanley import STANLEY, Stanley, StanleyGps, StanleyParams

__all__ = [
    "PP_GPS", "PP_VISION", "STANLEY", "DeadReckoning", "DeadReckoningParams", "LocalizationParams", "Observation",
    "PurePursuit", "PurePursuitGps", "PurePursuitParams", "PurePursuitVision", "ReferenceDriver",
    "ReferenceDriverParams", "Stanley", "StanleyGps", "StanleyParams", "SteeringCommand", "Tracker", "make_tracker",
    "register", "tracker_names",
]

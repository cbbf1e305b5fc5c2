"""Trackers: the common interface, the registry and the trackers themselves."""

from hybridtrack.trackers.base import (
    Observation,
    SteeringCommand,
    Tracker,
    make_tracker,
    register,
    tracker_names,
)

__all__ = ["Observation", "SteeringCommand", "Tracker", "make_tracker", "register", "tracker_names"]

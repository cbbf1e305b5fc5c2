"""Faults: seeded, time-windowed fault events on every sensor and the steering (model.py), what
they do to the measurements (inject.py). Fault campaigns: hybridtrack/campaign/faults.py. docs/faults.md."""

from hybridtrack.faults.inject import FaultInjector, GnssTamper
from hybridtrack.faults.model import (
    GROUPS,
    INTENSITIES,
    KINDS,
    Fault,
    FaultError,
    FaultKind,
    FaultSchedule,
    draw_schedule,
    fault_rng,
    parse_faults,
    scene_key,
)

__all__ = ["GROUPS", "INTENSITIES", "KINDS", "Fault", "FaultError", "FaultInjector", "FaultKind", "FaultSchedule",
           "GnssTamper", "draw_schedule", "fault_rng", "parse_faults", "scene_key"]

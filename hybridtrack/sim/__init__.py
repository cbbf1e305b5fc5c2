"""Closed-loop simulation: several sensor rates, explicit latencies, shadow mode, SimResult."""

from hybridtrack.sim.result import SimResult
from hybridtrack.sim.simulator import SimConfig, simulate

__all__ = ["SimConfig", "SimResult", "simulate"]

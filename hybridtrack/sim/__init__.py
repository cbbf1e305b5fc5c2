"""Closed-loop simulation: several sensor rates, explicit latencies, shadow mode, SimResult."""

from hybridtrack.sim.result import SafeState, SimResult
from hybridtrack.sim.simulator import SimConfig, Simulator, simulate

__all__ = ["SafeState", "SimConfig", "SimResult", "Simulator", "simulate"]

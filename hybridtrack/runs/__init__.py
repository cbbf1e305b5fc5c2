"""Runs judged against the reference driver: one tracker on one scenario (``hybridtrack sim``) and
the bench (every tracker on every scenario, ``hybridtrack bench``). Above ``sim`` and
``metrics``: it drives the simulator and scores its results."""

from hybridtrack.runs.reference import ReferenceSteer, run_bench, run_one

__all__ = ["ReferenceSteer", "run_bench", "run_one"]

"""Runs with their reference: ``run_one`` for ``hybridtrack sim``, ``run_bench`` for ``hybridtrack bench``.

Every tracker is judged against the reference driver on the same scenario and seed: the
reference drives once, with every other tracker in shadow mode (shadow RMSE(steer)), then each
tracker drives on its own (RMSE(steer) against the reference's steering at the same station).
The bench spreads these runs over an executor: a local process pool, or Ray (scale/); the vehicle
(``VehicleParams``, a picklable frozen dataclass) travels in every task, and every record names it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from hybridtrack.bags import recording
from hybridtrack.maps.scenario import Scenario, load_scenario
from hybridtrack.metrics import summarize
from hybridtrack.scale import make_executor
from hybridtrack.sim.result import SimResult
from hybridtrack.sim.simulator import simulate
from hybridtrack.trackers.registry import resolve
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020, VehicleParams

REFERENCE = "reference"


@dataclass(frozen=True)
class ReferenceSteer:
    """The reference driver's commands by station: what RMSE(steer) compares against (it has the
    two fields of a SimResult that ``summarize`` reads from a reference)."""

    s: np.ndarray
    steer_cmd: np.ndarray


def _check_names(scenarios: list[str], trackers: list[str]) -> None:
    for t in trackers:
        resolve(t)  # an unknown name, or a plugin that does not load: a typed error
    for s in scenarios:
        load_scenario(s)  # raises a clear error for an unknown name or a broken file


def run_one(scenario: str | Scenario, tracker: str, seed: int = 0, perception: str = "oracle",
            plot: str | Path | None = None, record: str | Path | None = None, live=None,
            vehicle: VehicleParams = IONIQ_ELECTRIC_2020) -> tuple[dict, SimResult]:
    """One tracker on one scenario (a name, a file, or a Scenario), with its reference run, both
    driving ``vehicle``: (JSON record, SimResult). ``record``: a folder to write the tracker's drive
    into as a bag; ``live``: a LiveSink to stream it to (hybridtrack.bags.live)."""
    if isinstance(scenario, Scenario):
        _check_names([], [tracker])
        sc = scenario
    else:
        _check_names([scenario], [tracker])
        sc = load_scenario(scenario)
    shadows = [] if tracker == REFERENCE else [tracker]
    taps = recording(record, sc.name, tracker, seed, live)
    with threadpool_limits(limits=1):  # one BLAS thread, as bench and campaign drive (scale.executor.run_task)
        ref = simulate(sc, REFERENCE, seed, perception=perception, shadows=shadows,
                       taps=taps if tracker == REFERENCE else None, vehicle=vehicle)
        res = ref if tracker == REFERENCE else simulate(sc, tracker, seed, perception=perception, taps=taps,
                                                        vehicle=vehicle)
    record = summarize(res, ref, ref.shadows.get(tracker))
    record["vehicle"] = vehicle.name
    if plot is not None:
        from hybridtrack.sim.plots import plot_run

        plot_run(res, ref, plot)
    return record, res


# --- the bench: two phases over a process pool ---

def _reference_task(args) -> tuple[str, dict, dict, ReferenceSteer, SimResult | None]:
    scenario, trackers, seed, perception, keep, record, vehicle = args
    sc = load_scenario(scenario)
    shadows = [t for t in trackers if t != REFERENCE]
    taps = recording(record, scenario, REFERENCE, seed) if REFERENCE in trackers else None
    ref = simulate(sc, REFERENCE, seed, perception=perception, shadows=shadows, taps=taps, vehicle=vehicle)
    shadow_vals = {t: ref.shadows[t] for t in shadows}
    rec = {**summarize(ref, ref), "vehicle": vehicle.name}
    return scenario, rec, shadow_vals, ReferenceSteer(ref.s, ref.steer_cmd), (ref if keep else None)


def _tracker_task(args) -> tuple[str, str, dict, SimResult | None]:
    scenario, tracker, seed, perception, ref_steer, shadow, keep, record, vehicle = args
    sc = load_scenario(scenario)
    res = simulate(sc, tracker, seed, perception=perception, taps=recording(record, scenario, tracker, seed),
                   vehicle=vehicle)
    rec = {**summarize(res, ref_steer, shadow), "vehicle": vehicle.name}
    return scenario, tracker, rec, (res if keep else None)


def run_bench(scenarios: list[str], trackers: list[str], seed: int = 0, perception: str = "oracle",
              workers: int | None = None, plots: str | Path | None = None,
              progress: Callable[[int, int, str], None] | None = None,
              record: str | Path | None = None, executor: str = "local", address: str | None = None,
              vehicle: VehicleParams = IONIQ_ELECTRIC_2020) -> list[dict]:
    """Every tracker on every scenario, driving ``vehicle``; returns the JSON records in (scenario,
    tracker) order. ``record``: a folder to write every tracker's drive into, one bag each;
    ``executor``: ``local`` (``workers`` processes) or ``ray`` (``address``: a cluster's)."""
    _check_names(scenarios, trackers)
    total = len(scenarios) * len(trackers) + (0 if REFERENCE in trackers else len(scenarios))
    done = 0
    records: dict[tuple[str, str], dict] = {}
    refs: dict[str, ReferenceSteer] = {}
    shadows: dict[str, dict] = {}
    results: dict[tuple[str, str], SimResult] = {}
    keep = plots is not None

    def tick(what: str) -> None:
        nonlocal done
        done += 1
        if progress:
            progress(done, total, what)

    with make_executor(executor, workers, address) as ex:
        ref_tasks = [(s, trackers, seed, perception, keep and REFERENCE in trackers, record, vehicle)
                     for s in scenarios]
        for scenario, rec, sh, ref, res in ex.map(_reference_task, ref_tasks,
                                                  lambda i, out: tick(f"{out[0]} / {REFERENCE}")):
            refs[scenario], shadows[scenario] = ref, sh
            if REFERENCE in trackers:
                records[(scenario, REFERENCE)] = rec
            if res is not None:
                results[(scenario, REFERENCE)] = res
        tasks = [(s, t, seed, perception, refs[s], shadows[s].get(t), keep, record, vehicle)
                 for s in scenarios for t in trackers if t != REFERENCE]
        for scenario, tracker, rec, res in ex.map(_tracker_task, tasks, lambda i, out: tick(f"{out[0]} / {out[1]}")):
            records[(scenario, tracker)] = rec
            if res is not None:
                results[(scenario, tracker)] = res
    if keep:
        from hybridtrack.sim.plots import plot_scenario_comparison, plot_timeline

        out = Path(plots)
        out.mkdir(parents=True, exist_ok=True)
        for s in scenarios:
            stem = Path(s).stem  # a built-in's name, or a scenario file's name without its folder
            runs = [results[(s, t)] for t in trackers if (s, t) in results]
            if runs:
                plot_scenario_comparison(runs, refs[s], out / f"{stem}.png")
            for t in ("hybrid-paper", "hybrid"):
                if (s, t) in results:
                    plot_timeline(results[(s, t)], out / f"{stem}_{t}_timeline.png")
    return [records[(s, t)] for s in scenarios for t in trackers]

"""Fault campaigns (``hybridtrack faults``): random fault schedules on scenarios, every tracker
driving each, and how each run ended.

Run ``i`` of a campaign with seed ``S`` draws its schedule from seed ``S + i`` and drives with
noise seed ``S + i``: ``--runs 1 --seed S+i`` replays it alone. Outcomes:

- ``in_lane``: the run completed inside its lane;
- ``safe_stop``: the degraded state (SPEC section 7) brought the car to a standstill inside the lane;
- ``left_lane``: the footprint left the lane corridor (``safe_stop_tried`` says whether a
  minimal-risk stop was under way when it did).
"""

from __future__ import annotations

import shlex
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hybridtrack.campaign.stats import wilson
from hybridtrack.errors import HybridtrackError, check_count
from hybridtrack.faults.model import FIRST_AT, INTENSITIES, KINDS, FaultError, draw_schedule
from hybridtrack.maps.scenario import Scenario, load_scenario
from hybridtrack.metrics import summarize
from hybridtrack.scale import error_text, make_executor
from hybridtrack.sim.result import SafeState, SimResult
from hybridtrack.sim.simulator import RUNOUT, simulate
from hybridtrack.trackers.registry import resolve
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020

OUTCOMES = ("in_lane", "safe_stop", "left_lane")
WORST = 10  # schedules listed as the worst
RECENT = 5.0  # [s] a failed run's record names the faults active in this time before it ended


class FaultCampaignError(HybridtrackError):
    """A fault campaign that cannot start: bad counts, unknown names."""


def drive_time(sc: Scenario) -> float:
    """[s] how long a drive of ``sc`` takes at its speed profile (where the schedule's events fall)."""
    hd = sc.hdmap
    s = hd.route.s
    keep = (s >= sc.start.s) & (s <= max(hd.length - RUNOUT, sc.start.s + 1.0))
    v = np.maximum(hd.speed_limit[keep], 1.0)
    return float(np.sum(np.diff(s[keep]) / v[1:])) if keep.sum() > 1 else 10.0


def outcome_of(res: SimResult) -> str:
    """``in_lane``, ``safe_stop`` (standing still inside the lane) or ``left_lane``."""
    if res.success:
        return "in_lane"
    reason = res.failure_reason or ""
    if reason.startswith("footprint crossed"):
        return "left_lane"
    return "safe_stop" if len(res.v) and float(res.v[-1]) < 0.5 else "left_lane"


def run_fault(args: tuple) -> dict:
    """One fault run: (scenario, tracker, seed, intensity, kinds, perception, vehicle) -> its record
    (``vehicle`` a VehicleParams)."""
    scenario, tracker, seed, intensity, kinds, perception, vehicle = args
    base = _base(args)
    try:
        sc = load_scenario(scenario)
        schedule = draw_schedule(seed, sc.name, drive_time(sc), intensity, kinds)
        base.update({"scenario": sc.name, "faults": [f.as_dict() for f in schedule.faults], "kinds": schedule.kinds()})
        res = simulate(sc, tracker, seed, perception=perception, faults=schedule, vehicle=vehicle)
    except Exception as exc:  # noqa: BLE001 - a crash inside a campaign is a record, never a lost run
        return _error(base, error_text(exc))
    rec = summarize(res)
    rec.pop("rmse_steer_deg", None)  # no reference drove: RMSE(steer) does not apply
    rec.pop("rmse_steer_shadow_deg", None)
    tried = bool(len(res.safe_state) and res.safe_state[-1] >= SafeState.MINIMAL_RISK_STOP)  # under way at the end
    end = float(res.t[-1]) if len(res.t) else 0.0
    recent = sorted({f.kind for f in schedule.faults if f.start <= end and f.end >= end - RECENT})
    return {**base, **rec, "outcome": outcome_of(res), "safe_stop_tried": tried,
            "failure_reason": res.failure_reason, "failed_at_m": res.failed_at_m,
            "failed_at_s": None if res.success else end, "faults_at_failure": None if res.success else recent}


def _base(args: tuple) -> dict:
    """What a run's record says before it runs: the task's names, vehicle and seed, and how to replay it."""
    scenario, tracker, seed, intensity, kinds, perception, vehicle = args
    return {"scenario": Path(scenario).stem, "tracker": tracker, "seed": seed, "intensity": intensity, "faults": [],
            "kinds": [], "vehicle": vehicle.name,
            "replay": replay_command(scenario, tracker, seed, intensity, kinds, perception, vehicle)}


def _error(base: dict, error: str) -> dict:
    return {**base, "outcome": "error", "success": False, "error": error, "safe_stop_tried": False,
            "failure_reason": f"error: {error}", "failed_at_m": None}


def replay_command(scenario: str, tracker: str, seed: int, intensity: str, kinds: list[str] | None,
                   perception: str, vehicle=None) -> str:
    """The command that runs this one fault run again, alone (``--vehicle``: the file the vehicle
    was read from, or its name, unless it is the default Ioniq)."""
    args = ["hybridtrack", "faults", "--scenario", str(scenario), "--runs", "1", "--seed", str(seed), "--intensity",
            intensity, "--tracker", tracker, *[a for k in kinds or [] for a in ("--kind", k)]]
    if perception != "oracle":
        args += ["--perception", perception]
    if vehicle is not None and vehicle != IONIQ_ELECTRIC_2020:
        args += ["--vehicle", vehicle.source or vehicle.name]
    return shlex.join(args)


def _rates(recs: list[dict]) -> dict:
    n = len(recs)
    out: dict = {"runs": n}
    for o in OUTCOMES:
        k = sum(1 for r in recs if r["outcome"] == o)
        lo, hi = wilson(k, n)
        out[o] = {"count": k, "rate": k / n if n else None, "wilson95": [lo, hi]}
    out["errors"] = sum(1 for r in recs if r["outcome"] == "error")
    out["left_lane_without_stop"] = sum(1 for r in recs if r["outcome"] == "left_lane" and not r["safe_stop_tried"])
    return out


def summarize_faults(records: list[dict], trackers: list[str]) -> dict:
    """Per tracker (and intensity): the outcome rates with Wilson 95 % intervals; per fault kind the
    same over the runs whose schedule has that kind; the worst schedules (left the lane first)."""
    summary: dict = {"trackers": trackers, "intensities": sorted({r["intensity"] for r in records},
                                                                 key=list(INTENSITIES).index)}
    for t in trackers:
        mine = [r for r in records if r["tracker"] == t]
        entry = _rates(mine)
        entry["by_intensity"] = {i: _rates([r for r in mine if r["intensity"] == i]) for i in summary["intensities"]}
        entry["by_kind"] = {k: _rates([r for r in mine if k in r["kinds"]]) for k in KINDS
                            if any(k in r["kinds"] for r in mine)}
        summary[t] = entry
    bad = [r for r in records if r["outcome"] != "in_lane"]
    order = {"left_lane": 0, "safe_stop": 1, "error": 2}
    bad.sort(key=lambda r: (order[r["outcome"]], r["tracker"], r["scenario"], r["seed"]))
    summary["worst"] = [{"scenario": r["scenario"], "tracker": r["tracker"], "seed": r["seed"],
                         "intensity": r["intensity"], "outcome": r["outcome"], "kinds": r["kinds"],
                         "failure_reason": r.get("failure_reason"), "replay": r["replay"]} for r in bad[:WORST]]
    return summary


def run_faults(scenarios: list[str], trackers: list[str], runs: int = 100, seed: int = 0,
               intensities: list[str] | None = None, kinds: list[str] | None = None, perception: str = "oracle",
               workers: int | None = None, executor: str = "local", address: str | None = None,
               progress: Callable[[int, int, str], None] | None = None, vehicle=IONIQ_ELECTRIC_2020) -> dict:
    """``runs`` schedules per scenario and intensity, each driven by every tracker in ``vehicle`` (a
    VehicleParams). Returns {"runs": [...], "summary": {...}}, runs in (scenario, intensity, run,
    tracker) order."""
    check_count("--runs", runs, 1, FaultCampaignError)
    check_count("--seed", seed, 0, FaultCampaignError)
    intensities = list(dict.fromkeys(intensities or ["mid"]))
    for i in intensities:
        if i not in INTENSITIES:
            raise FaultCampaignError(f"unknown intensity {i!r}; valid: {', '.join(INTENSITIES)}")
    for k in kinds or []:
        if k not in KINDS:
            raise FaultError(f"unknown fault kind {k!r}; valid kinds: {', '.join(KINDS)}")
    if not scenarios:
        raise FaultCampaignError("a fault campaign needs at least one scenario")
    if not trackers:
        raise FaultCampaignError("a fault campaign needs at least one tracker")
    trackers = list(dict.fromkeys(trackers))
    for t in trackers:
        resolve(t)
    for s in scenarios:  # an unknown name or a broken file: a clear error before any run
        if drive_time(load_scenario(s)) <= FIRST_AT:
            raise FaultCampaignError(f"{s}: the drive takes under {FIRST_AT:g} s, too short for a fault schedule")
    tasks = [(s, t, seed + k, i, list(kinds) if kinds else None, perception, vehicle)
             for s in scenarios for i in intensities for k in range(runs) for t in trackers]
    out: dict[int, dict] = {}
    with make_executor(executor, workers, address) as ex:
        for n, (i, ok, rec) in enumerate(ex.unordered(run_fault, tasks), start=1):
            if not ok:  # its worker died under it
                rec = _error(_base(tasks[i]), f"the worker process died: {error_text(rec)}")
            out[i] = rec
            if progress:
                progress(n, len(tasks), f"{rec['scenario']} / {rec['tracker']} / seed {rec['seed']}")
    records = [out[i] for i in range(len(tasks))]
    return {"runs": records, "summary": summarize_faults(records, trackers)}


__all__ = ["OUTCOMES", "FaultCampaignError", "drive_time", "outcome_of", "run_fault", "run_faults",
           "summarize_faults"]

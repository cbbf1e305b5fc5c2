"""Robustness campaigns: every tracker on every road and noise seed, as the bench does (the
reference drives once with every other tracker in shadow mode, then each tracker drives), spread
over a process pool one drive at a time.

Nothing is dropped: a file that does not load is reported by name (the others still run), and a
run that crashes becomes an error record (``success`` false, ``error`` the exception).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from hybridtrack.bags import recording
from hybridtrack.campaign.failures import classify, clean, failure_fields, road_curves
from hybridtrack.campaign.stats import REFERENCE, summarize_campaign
from hybridtrack.errors import HybridtrackError, check_count
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.metrics import METRIC_KEYS, summarize
from hybridtrack.scale import error_text, make_executor
from hybridtrack.sim.simulator import simulate
from hybridtrack.trackers.registry import BUILTINS, resolve
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020, VehicleParams

SCENARIO_SUFFIXES = (".yaml", ".yml")


class CampaignError(HybridtrackError):
    """A campaign that cannot start: no roads, bad counts, unknown trackers."""


def discover(folder: str | Path) -> list[Path]:
    """The scenario files of a folder (``*.yaml``, ``*.yml``), sorted by name."""
    folder = Path(folder)
    if not folder.is_dir():
        raise CampaignError(f"{folder} is not a directory of scenario files")
    files = sorted(p for p in folder.iterdir() if p.suffix in SCENARIO_SUFFIXES and p.is_file())
    if not files:
        raise CampaignError(f"{folder} holds no scenario files (*.yaml, *.yml)")
    return files


def _error_record(scenario: str, file: str, tracker: str, seed: int, error: str, vehicle: str) -> dict:
    rec = dict.fromkeys(METRIC_KEYS)
    rec.update({"scenario": scenario, "tracker": tracker, "seed": seed, "success": False, "file": file,
                "failure_reason": f"error: {error}", "error": error, "failed_at_m": None, "vehicle": vehicle})
    rec["cause"] = "error"
    return rec


def run_drive(file: str, trackers: list[str], seed: int, perception: str = "oracle", keep: bool = False,
              record: str | None = None, vehicle: VehicleParams = IONIQ_ELECTRIC_2020) -> dict:
    """One road with one noise seed: the reference (every other tracker in its shadow), then each
    tracker, all driving ``vehicle``. Returns {"road", "records"} (and "results", the SimResults,
    with ``keep``), or {"file", "broken"} when the file does not load. ``record``: a folder for one
    bag per drive."""
    try:
        sc = load_scenario(file)
    except HybridtrackError as exc:
        return {"file": file, "broken": str(exc)}
    except Exception as exc:  # noqa: BLE001 - whatever a malformed file trips, it is reported by name
        return {"file": file, "broken": error_text(exc)}
    road = {"file": file, "scenario": sc.name, "length_m": sc.hdmap.length, "curves": road_curves(sc)}
    try:
        ref = simulate(sc, REFERENCE, seed, perception=perception, shadows=[t for t in trackers if t != REFERENCE],
                       taps=recording(record, file, REFERENCE, seed), vehicle=vehicle)
    except Exception as exc:  # noqa: BLE001 - a crash inside a campaign is a record, never a lost run
        err = f"in the reference run: {error_text(exc)}"
        return {"road": road, "records": [_error_record(sc.name, file, t, seed, err, vehicle.name) for t in trackers]}
    records, results = [], {}
    for t in trackers:
        try:
            res = ref if t == REFERENCE else simulate(sc, t, seed, perception=perception,
                                                      taps=recording(record, file, t, seed), vehicle=vehicle)
            rec = summarize(res, ref, ref.shadows.get(t))
            rec["file"] = file
            rec["vehicle"] = vehicle.name
            if not rec["success"]:
                rec["failure"] = failure_fields(res)
                rec["cause"] = classify(rec)
            if keep:
                results[t] = res
        except Exception as exc:  # noqa: BLE001
            rec = _error_record(sc.name, file, t, seed, error_text(exc), vehicle.name)
        if t in ref.extras.get("shadow_errors", {}):  # its shadow RMSE(steer) lacks the cycles after the crash
            rec["shadow_error"] = ref.extras["shadow_errors"][t]
        records.append(clean(rec))
    out = {"road": road, "records": records}
    if keep:
        out["results"] = results
    return out


def _task(args) -> dict:
    return run_drive(*args)


def check_counts(**counts: int) -> None:
    for name, value in counts.items():
        check_count(f"--{name}", value, 1, CampaignError)


def run_campaign(files: list[str | Path], trackers: list[str] | None = None, seeds: list[int] | None = None,
                 workers: int | None = None, perception: str = "oracle",
                 progress: Callable[[int, int, str], None] | None = None, record: str | Path | None = None,
                 executor: str = "local", address: str | None = None,
                 vehicle: VehicleParams = IONIQ_ELECTRIC_2020) -> dict:
    """Every tracker on every (file, seed), driving ``vehicle``. Returns {"runs", "summary", "roads",
    "broken"}: ``runs`` in (file, seed, tracker) order, ``broken`` the files that did not load, by
    name. ``executor``: ``local`` (a pool of ``workers`` processes) or ``ray`` (``address``: a
    cluster's); the vehicle travels in every task."""
    trackers = list(trackers or BUILTINS)
    seeds = list(seeds if seeds is not None else [0])
    if not files:
        raise CampaignError("a campaign needs at least one scenario file")
    if not seeds:
        raise CampaignError("a campaign needs at least one noise seed")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise CampaignError(f"noise seeds must be non-negative integers, got {s!r}")
    for t in trackers:
        resolve(t)  # an unknown name, or a plugin that does not load: a typed error before any run
    trackers = list(dict.fromkeys(trackers))  # a tracker named twice runs once
    if REFERENCE not in trackers:
        trackers = [REFERENCE, *trackers]  # every run is judged against it
    if workers is not None:
        check_counts(workers=workers)
    files = [str(f) for f in files]
    tasks = [(f, trackers, s, perception, False, None if record is None else str(record), vehicle)
             for f in files for s in seeds]
    total = len(tasks) * len(trackers)
    done = 0
    outputs: dict[int, dict] = {}

    def collect(i: int, out: dict) -> None:
        nonlocal done
        outputs[i] = out
        done += len(trackers)
        if progress:
            progress(done, total, Path(tasks[i][0]).stem + f" / seed {tasks[i][2]}")

    with make_executor(executor, workers, address) as ex:
        for i, ok, out in ex.unordered(_task, tasks):
            if not ok:  # its worker died under it (a crash below Python, out of memory)
                f, s = tasks[i][0], tasks[i][2]
                err = f"the worker process died: {error_text(out)}"
                out = {"road": {"file": f, "scenario": Path(f).stem, "length_m": None, "curves": []},
                       "records": [_error_record(Path(f).stem, f, t, s, err, vehicle.name) for t in trackers]}
            collect(i, out)
    runs, roads, broken = [], {}, {}
    for i in range(len(tasks)):
        out = outputs[i]
        if "broken" in out:
            broken[out["file"]] = out["broken"]
            continue
        roads.setdefault(out["road"]["file"], out["road"])
        runs += out["records"]
    if not runs:
        raise CampaignError("no scenario file could be loaded: " + "; ".join(f"{f}: {e}" for f, e in broken.items()))
    summary = summarize_campaign(runs, trackers)
    summary["trackers"] = trackers
    summary["broken_files"] = [{"file": f, "error": e} for f, e in broken.items()]
    summary["errors"] = sum(1 for r in runs if r.get("error"))
    return {"runs": runs, "summary": summary, "roads": list(roads.values())}


__all__ = ["CampaignError", "check_counts", "discover", "run_campaign", "run_drive"]

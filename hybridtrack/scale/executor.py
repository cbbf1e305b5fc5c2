"""Where the runs of a bench, a campaign or a fault campaign execute: a local process pool (the
default) or a Ray cluster (``--executor ray``, docs/scale.md).

Each task is a picklable tuple of arguments to a module-level function; its result depends on
nothing but those arguments (every random stream comes from the seeds in them), so the results
are the same, task for task, whichever executor ran them and in whatever order they finished.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from threadpoolctl import threadpool_limits

from hybridtrack.errors import HybridtrackError, check_count

EXECUTORS = ("local", "ray")


class ExecutorError(HybridtrackError):
    """An executor that cannot start: an unknown name, Ray not installed, a cluster not reachable."""


def error_text(exc: BaseException) -> str:
    """An exception in one line, with the file and line it came from."""
    where = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
    at = f" (at {Path(where.filename).name}:{where.lineno})" if where else ""
    return f"{type(exc).__name__}: {exc}{at}"


def check_executor(name: str, address: str | None = None) -> None:
    if name not in EXECUTORS:
        raise ExecutorError(f"unknown executor {name!r}; valid: {', '.join(EXECUTORS)}")
    if address is not None and name != "ray":
        raise ExecutorError("--address is the address of a Ray cluster: it needs --executor ray")
    if address is not None and (not isinstance(address, str) or not address.strip()):
        raise ExecutorError(f"--address must be a Ray cluster's address (host:port, or 'auto'), got {address!r}")


def run_task(fn: Callable, task: tuple):
    """``fn(task)`` with every BLAS and OpenMP pool of the process at one thread.

    A run's matrices are tiny (4 x 4 solves, 15 x 248 products): a second BLAS thread never
    helps them, and OpenBLAS's idle threads spin after every call, taking the core from the run
    beside it. On this 2-core machine a one-process drive took 11 % less time with one thread,
    with results identical to the last bit (docs/scale.md). The limits are restored afterwards."""
    with threadpool_limits(limits=1):
        return fn(task)


class _Executor:
    """What every executor shares: ``workers`` checked, ``map`` in task order over ``unordered``."""

    def __init__(self, workers: int | None = None):
        self.workers = workers if workers is not None else min(2, os.cpu_count() or 1)
        check_count("--workers", self.workers, 1, ExecutorError)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass

    def unordered(self, fn: Callable, tasks: list[tuple]) -> Iterator[tuple[int, bool, object]]:
        raise NotImplementedError

    def map(self, fn: Callable, tasks: list[tuple], done: Callable[[int, object], None] | None = None) -> list:
        return ordered(self, fn, tasks, done)


class LocalExecutor(_Executor):
    """A process pool of ``workers`` processes (1: in this process)."""

    def unordered(self, fn: Callable, tasks: list[tuple]) -> Iterator[tuple[int, bool, object]]:
        """(index, True, result) for each task as it finishes; (index, False, exception) for a task
        whose worker process died under it. A dead worker breaks the pool and fails every task
        still in it: those run again in a fresh pool; after a break in which no task finished, the
        next one runs alone, and if it kills its worker too, it (and only it) is given up."""
        if self.workers == 1:
            for i, task in enumerate(tasks):
                yield i, True, run_task(fn, task)
            return
        todo, alone = list(range(len(tasks))), False
        while todo:
            batch = todo[:1] if alone else todo
            failed: list[int] = []
            with ProcessPoolExecutor(max_workers=1 if alone else self.workers) as pool:
                pending = {pool.submit(run_task, fn, tasks[i]): i for i in batch}
                while pending:
                    finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        i = pending.pop(fut)
                        try:
                            out = fut.result()
                        except BrokenProcessPool as exc:  # a worker died: every task still in the pool fails
                            if not alone:
                                failed.append(i)
                                continue
                            yield i, False, exc
                            continue
                        yield i, True, out
            progressed = len(failed) < len(batch)
            todo = sorted(failed) + todo[len(batch):]
            alone = not alone and not progressed


class RayExecutor(_Executor):
    """Tasks as Ray remote functions (one CPU each). Without ``address`` a local Ray instance of
    ``workers`` CPUs is started on 127.0.0.1 and shut down at the end; with one (``host:port`` of a
    head node, or ``auto``) the existing cluster is joined and left running."""

    def __init__(self, workers: int | None = None, address: str | None = None):
        check_executor("ray", address)
        try:
            import ray
        except ImportError as exc:
            raise ExecutorError("--executor ray needs Ray: pip install 'hybridtrack[ray]'") from exc
        super().__init__(workers)
        self.ray, self.address = ray, address
        self._started = False

    def __enter__(self):
        ray = self.ray
        if not ray.is_initialized():
            kwargs = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
            try:
                if self.address is None:
                    ray.init(num_cpus=self.workers, _node_ip_address="127.0.0.1", **kwargs)
                else:
                    ray.init(address=self.address, **kwargs)
            except Exception as exc:  # noqa: BLE001 - Ray's own errors: name the address
                where = f"the Ray cluster at {self.address}" if self.address else "a local Ray instance"
                raise ExecutorError(f"could not start or join {where}: {error_text(exc)}") from exc
            self._started = True
        return self

    def __exit__(self, *exc) -> None:
        if self._started:
            self.ray.shutdown()
            self._started = False

    def unordered(self, fn: Callable, tasks: list[tuple]) -> Iterator[tuple[int, bool, object]]:
        """(index, True, result) as tasks finish; (index, False, exception) for one that failed in Ray
        (its worker died, the node was lost)."""
        ray = self.ray
        remote = ray.remote(num_cpus=1, max_retries=1)(run_task)
        refs = {remote.remote(fn, task): i for i, task in enumerate(tasks)}
        pending = list(refs)
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for ref in ready:
                    try:
                        yield refs[ref], True, ray.get(ref)
                    except Exception as exc:  # noqa: BLE001 - a task Ray could not run
                        yield refs[ref], False, exc
        finally:  # given up early (a task's error raised): the rest must not go on running on the cluster
            for ref in pending:
                ray.cancel(ref, force=True)


def ordered(executor, fn: Callable, tasks: list[tuple], done: Callable[[int, object], None] | None = None) -> list:
    """The results in the order of ``tasks`` (``done(i, result)`` as each finishes); a task's own
    typed error is raised as it is, one that could not run (its worker died) as an ExecutorError."""
    out: dict[int, object] = {}
    for i, ok, res in executor.unordered(fn, tasks):
        if not ok:
            cause = getattr(res, "cause", None)  # a Ray task error wraps the task's own exception
            if isinstance(cause, HybridtrackError):
                raise cause
            raise ExecutorError(f"task {i} could not run: {error_text(res)}") from res
        out[i] = res
        if done is not None:
            done(i, res)
    return [out[i] for i in range(len(tasks))]


def make_executor(name: str = "local", workers: int | None = None, address: str | None = None):
    """``local`` (a process pool) or ``ray`` (a local Ray instance, or the cluster at ``address``);
    use it as a context manager."""
    check_executor(name, address)
    return RayExecutor(workers, address) if name == "ray" else LocalExecutor(workers)

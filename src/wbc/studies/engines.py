"""Where a study's trials run: a local process pool (`LocalEngine`) or a Ray cluster (`RayEngine`).

Both take a module-level function ``run(trial) -> row`` and yield ``(trial, row, wall_s, cpu_s)``
as trials finish (in any order); the rows themselves depend only on the trials.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from wbc.exceptions import WbcError
from wbc.studies.trials import Trial

__all__ = ["ENGINES", "EngineError", "LocalEngine", "RayEngine", "make_engine"]

ENGINES = ("local", "ray")

Run = Callable[[Trial], dict[str, Any]]
Finished = tuple[Trial, dict[str, Any], float, float]


class EngineError(WbcError):
    """An engine that cannot start: bad number of workers, Ray missing or unreachable."""


def _timed(run: Run, trial: Trial) -> tuple[dict[str, Any], float, float]:
    """The row, the wall time [s] and the CPU time [s] of the worker's process for one trial."""
    t0, c0 = time.perf_counter(), time.process_time()
    row = run(trial)
    return row, time.perf_counter() - t0, time.process_time() - c0


def _worker_init() -> None:
    """A pool worker leaves Ctrl-C to the parent (which stops the study cleanly)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _one_thread() -> None:
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # one process per core, no nested threads


def _check_jobs(jobs: int | None) -> int | None:
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or not 1 <= jobs <= 1024):
        raise EngineError(f"jobs must be an integer in 1..1024, got {jobs!r}")
    return jobs


class LocalEngine:
    """A pool of ``jobs`` processes (default: the number of CPUs; 1: in this process)."""

    name = "local"

    def __init__(self, jobs: int | None = None):
        self.workers = _check_jobs(jobs) or os.cpu_count() or 1

    def start(self) -> None:
        """Nothing to start: the pool is made by `run`."""

    def run(self, run: Run, trials: Sequence[Trial]) -> Iterator[Finished]:
        if self.workers == 1 or len(trials) <= 1:
            for trial in trials:
                yield trial, *_timed(run, trial)
            return
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        _one_thread()
        ctx = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(max_workers=min(self.workers, len(trials)), mp_context=ctx,
                                   initializer=_worker_init)
        try:
            futures = {pool.submit(_timed, run, t): t for t in trials}
            for future in as_completed(futures):
                yield futures[future], *future.result()
        finally:  # an interruption (Ctrl-C, an error) drops the trials not yet finished
            pool.shutdown(wait=False, cancel_futures=True)


class RayEngine:
    """Ray tasks, one CPU each: on a local Ray instance of ``jobs`` CPUs (default: all), or on
    the cluster at ``address`` (``"auto"``: the one this node belongs to, `ray start`)."""

    name = "ray"

    def __init__(self, address: str | None = None, jobs: int | None = None):
        self.address = address
        self.jobs = _check_jobs(jobs)
        self.workers = 0

    def start(self) -> None:
        """Connect to (or start) Ray; raises EngineError if Ray is missing or unreachable."""
        try:
            import ray
        except ImportError:
            raise EngineError("--engine ray needs Ray: pip install -e '.[ray]'") from None
        _one_thread()
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if self.address is None:
                kwargs["num_cpus"] = self.jobs or os.cpu_count() or 1
            try:
                ray.init(address=self.address, **kwargs)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise EngineError(f"cannot connect to Ray at {self.address!r}: "
                                  f"{' '.join(str(exc).split())}") from None
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = min(cpus, self.jobs) if self.jobs else cpus

    def run(self, run: Run, trials: Sequence[Trial]) -> Iterator[Finished]:
        import ray

        if not self.workers:
            self.start()
        task = ray.remote(num_cpus=1, max_retries=0)(_timed)
        run_ref = ray.put(run)
        pending: dict[Any, Trial] = {}
        queue = list(trials)
        try:
            while queue or pending:
                while queue and len(pending) < 2 * self.workers:  # a short queue: Ctrl-C is quick
                    trial = queue.pop(0)
                    pending[task.remote(run_ref, trial)] = trial
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    yield pending.pop(ref), *ray.get(ref)
        finally:  # an interruption cancels the trials still queued or running
            for ref in pending:
                try:
                    ray.cancel(ref, force=True)
                except Exception:  # a task that finished meanwhile
                    pass


def make_engine(name: str, jobs: int | None = None, address: str | None = None) -> LocalEngine | RayEngine:
    """The engine called ``name`` (`ENGINES`); ``address`` is for Ray only."""
    if name not in ENGINES:
        raise EngineError(f"unknown engine {name!r}; choose one of {', '.join(ENGINES)}")
    if name == "local":
        if address is not None:
            raise EngineError("--address is for --engine ray")
        return LocalEngine(jobs)
    return RayEngine(address, jobs)

"""A second process that compiles part of the kernels while a first run compiles the rest.

A fresh install's first run compiles its numba kernels one after the other in one process.
`start` (called with the compile notice) spawns ``python -m wbc.controller.prewarm``, which
compiles into the same cache the solver's `solve_stack` (a third of the compile, inside the
default stack's fused tick) and the supervisor's kernels the run compiles after its first
tick; the run waits for each of them where it would compile it, and numba loads it from the
cache instead. The same code for the same types, compiled elsewhere: the same results (a
run's log is bit-identical). On one core, or with ``WBC_NO_PREWARM`` set, nothing is spawned.
"""

from __future__ import annotations

import atexit
import os
import shutil
import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

from wbc import kernels

__all__ = ["plan", "start"]

_process: subprocess.Popen | None = None


def plan() -> tuple:
    """(kernel, argument types) in the order the second process compiles them: the types
    of a default-stack run's calls (tests/test_prewarm.py checks them against the cache)."""
    from numba.core import types as t

    from wbc.controller import compiled as controller_kernels
    from wbc.sensing import compiled as sensing_kernels
    from wbc.solver import compiled as solver_kernels

    f, i, b, yes = t.float64, t.int64, t.boolean, t.literal(True)
    a1, a2, f2 = t.float64[::1], t.float64[:, ::1], t.Array(t.float64, 2, "F")
    r1, i1 = t.Array(t.float64, 1, "C", readonly=True), t.int64[::1]
    return (
        (solver_kernels.solve_stack, (a2, a1, i1, a1, yes, a1, i, f, f, f, yes, a1, a1, a1, a1)),
        (sensing_kernels.copy_finite, (a1, a1)),
        (sensing_kernels.limit_cycle_track, (a1, a1, r1, r1, b, b, f, b, f, f, f, f)),
        (controller_kernels.command_check, (a1, a1, a1, a1, a1, f)),
        (sensing_kernels.encoder_noise, (a2, i, a1, f, a1, a1, f, f, a1)),
        (sensing_kernels.echo_lag, (a2, i, i, a1, f)),
        (sensing_kernels.imu_up, (f, f, f, a1, a1, f, f, f, f)),
        (sensing_kernels.support_check,
         (a2, b, f2, f2, f, f, f, a1, a2, a1, a2, a1, a2, f, a2, b, b)),
    )


def start() -> bool:
    """Spawn the second process (once, on a machine with two cores or more) and make this
    one wait for each kernel of `plan` where it would compile it. True when spawned."""
    global _process
    if (_process is not None or not kernels.ENABLED or (os.cpu_count() or 1) < 2
            or os.environ.get("WBC_NO_PREWARM", "") not in ("", "0")):
        return False
    folder = Path(tempfile.mkdtemp(prefix="wbc-prewarm-"))
    try:
        _process = subprocess.Popen([sys.executable, "-m", "wbc.controller.prewarm", str(folder)],
                                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL)
    except OSError:
        return False
    for k, (kernel, args) in enumerate(plan()):
        kernels.await_compile(kernel, args, partial(_wait, _process, folder / str(k)))
    atexit.register(_reap, _process)
    return True


def _reap(process: subprocess.Popen) -> None:
    """At exit: let the second process finish (it is done by the end of a run's first tick)."""
    try:
        process.wait(timeout=10.0)
    except subprocess.TimeoutExpired:
        pass


def _wait(process: subprocess.Popen, done: Path, timeout: float = 120.0) -> None:
    """Until the second process has compiled the kernel (``done`` exists) or has ended."""
    end = time.monotonic() + timeout
    while not done.exists() and process.poll() is None and time.monotonic() < end:
        time.sleep(0.01)


def _compile_all(folder: Path) -> None:
    try:
        for k, (kernel, args) in enumerate(plan()):
            try:
                kernel.compile(args)
            finally:
                (folder / str(k)).touch()
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    _compile_all(Path(sys.argv[1]))

"""A dependency-free progress line on stderr for long runs."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path


class Progress:
    """``update(done)`` redraws ``label [####    ] 42%  3.1 s sim, 4.2x real time`` at most
    every 0.2 s on a terminal; elsewhere (CI, pipes) it prints a line every 10 %."""

    def __init__(self, total: int, label: str = "", enabled: bool = True, dt: float = 0.001):
        self.total = max(int(total), 1)
        self.label = label
        self.enabled = enabled
        if enabled:
            announce_compile()
        self.dt = dt
        self.tty = sys.stderr.isatty()
        self._start = time.perf_counter()
        self._rate_from = 0
        self._last = 0.0
        self._last_decile = -1

    def restart_rate(self, done: int) -> None:
        """Measure the rate from now and ``done`` ticks on (the run's summary leaves its first
        warm-up ticks out of the real-time factor; the progress line does the same)."""
        self._start = time.perf_counter()
        self._rate_from = done

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        frac = min(done / self.total, 1.0)
        if self.tty:
            if now - self._last < 0.2 and done < self.total:
                return
            self._last = now
            bar = "#" * int(30 * frac)
            print(f"\r{self.label} [{bar:<30}] {100 * frac:3.0f}% {self._rate(done, now)}",
                  end="", file=sys.stderr, flush=True)
        else:
            decile = int(10 * frac)
            if decile > self._last_decile:
                self._last_decile = decile
                print(f"{self.label} {100 * frac:3.0f}% {self._rate(done, now)}", file=sys.stderr,
                      flush=True)

    def _rate(self, done: int, now: float) -> str:
        wall = max(now - self._start, 1e-9)
        rate = (done - self._rate_from) * self.dt / wall
        return f"{done * self.dt:6.1f} s sim, {rate:4.1f}x real time"

    def close(self) -> None:
        if self.enabled and self.tty:
            print(file=sys.stderr)


def kernels_cached() -> bool:
    """True when numba's on-disk cache holds wbc's compiled kernels, newer than their source
    (``wbc/__pycache__/kernels.*.nbi``, or numba's other cache folders); False when the next
    run compiles them (30–35 s of CPU; 22–25 s on two free cores: `wbc.controller.prewarm`)."""
    from wbc import kernels
    from wbc.kernel_cache import cache_folders

    if not kernels.ENABLED:
        return True  # the NumPy path compiles nothing
    source = Path(kernels.__file__)
    stamp = source.stat().st_mtime
    for folder in cache_folders(source):
        index = list(folder.glob("kernels.*.nbi")) if folder.is_dir() else []
        # any index newer than the source: numba has compiled this version (the index files
        # of kernels removed since stay behind with older stamps)
        if index and any(f.stat().st_mtime >= stamp for f in index):
            return True
    return False


_announced = False


def announce_compile() -> None:
    """Print `compile_notice` on stderr once per process, when there is one: a long run calls
    it as it starts (after its settings were checked), so a user error stays one line."""
    global _announced
    notice = None if _announced else compile_notice()
    if notice is not None:
        print(notice, file=sys.stderr, flush=True)
        _announced = True
        from wbc.controller import prewarm

        prewarm.start()  # a second process compiles part of the kernels meanwhile


def compile_notice() -> str | None:
    """The line to print before a run that will compile the kernels first, else None."""
    if kernels_cached():
        return None
    return ("compiling the numba kernels (first run on this machine: about 25 s on 2 free cores, "
            "30-35 s on one; cached for the next runs)...")


class CountBar:
    """``LABEL [#####     ] 42/272 UNIT  1m10s, ETA 2m30s`` on stderr for a batch of runs
    (at most every 0.2 s on a terminal, every 10 % elsewhere); ``skipped`` runs were done before
    (a resumed study)."""

    def __init__(self, label: str, total: int, unit: str = "runs", skipped: int = 0,
                 enabled: bool = True):
        self.label, self.total, self.unit = label, max(int(total), 1), unit
        self.skipped, self.enabled = skipped, enabled
        if enabled:
            announce_compile()
        self.tty = sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self._decile = -1
        self._last = 0.0

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if self.tty and now - self._last < 0.2 and done < self.total:
            return
        self._last = now
        frac = done / self.total
        wall = now - self.t0
        eta = wall / frac - wall if frac > 0 else float("nan")
        resumed = f" ({self.skipped} already done)" if self.skipped else ""
        text = (f"{self.label} [{'#' * int(30 * frac):<30}] {done}/{self.total} {self.unit}"
                f"{resumed}  {clock(wall)}, ETA {clock(eta)}")
        if self.tty:
            print("\r" + text, end="", file=sys.stderr, flush=True)
        elif int(10 * frac) > self._decile:
            self._decile = int(10 * frac)
            print(text, file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.enabled and self.tty:
            print(file=sys.stderr)


def clock(seconds: float) -> str:
    """A duration as ``42s``, ``3m05s`` or ``1h02m`` (``?`` when not finite)."""
    if not math.isfinite(seconds):
        return "?"
    m, s = divmod(round(seconds), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m" if h else (f"{m}m{s:02d}s" if m else f"{s}s")

"""A dependency-free progress line on stderr for long runs."""

from __future__ import annotations

import sys
import time


class Progress:
    """``update(done)`` redraws ``label [####    ] 42%  3.1 s sim, 4.2x real time`` at most
    every 0.2 s on a terminal; elsewhere (CI, pipes) it prints a line every 10 %."""

    def __init__(self, total: int, label: str = "", enabled: bool = True, dt: float = 0.001):
        self.total = max(int(total), 1)
        self.label = label
        self.enabled = enabled
        self.dt = dt
        self.tty = sys.stderr.isatty()
        self._start = time.perf_counter()
        self._last = 0.0
        self._last_decile = -1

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
        sim = done * self.dt
        return f"{sim:6.1f} s sim, {sim / wall:4.1f}x real time"

    def close(self) -> None:
        if self.enabled and self.tty:
            print(file=sys.stderr)

"""Command latency (`LatencyMonitor`): the commands echoed by the servo boards matched
against the ones sent; see `wbc.sensing.plausibility`."""

from __future__ import annotations

import numpy as np

from wbc import kernels
from wbc.sensing.compiled import LATENCY_SLOTS, echo_lag
from wbc.sensing.faultlog import FaultLog
from wbc.sensing.state import OptionalSlot, Slot

_SLOT = LATENCY_SLOTS.index

DELAY_FALLBACK = ("ZMP regulator faded out (the delay exceeds the margin its gains were "
                  "designed for: it would oscillate)")


class LatencyMonitor:
    """Measures how many ticks late the servos apply the commands (see the module docstring).

    n: joints; depth: how many past commands are kept; expected: the normal lag [ticks] (0: the
    command sent last tick is the one held now: the plant's nominal command delay); excess: how
    many more ticks are a fault; confirm: for how many ticks in a row; tolerated: how many
    ticks beyond ``expected`` the ZMP regulator is designed to stand (its ``delay_margin``): a
    delay within it is reported but needs no fallback (`beyond_margin` stays False). jit: the
    history search in one compiled call (`wbc.sensing.compiled.echo_lag`; None: when numba is
    available), the same lag as the NumPy path. The ring's position and count live in the
    state array ``_st`` (`LATENCY_SLOTS`), for the supervisor's compiled tick.
    """

    _head = Slot(_SLOT("head"), int)
    _count = Slot(_SLOT("count"), int)
    _tick = Slot(_SLOT("tick"), int)
    lag = OptionalSlot(_SLOT("lag"), _SLOT("has_lag"), int)
    #: the largest lag since a delay was detected (None: no delay detected)
    worst = OptionalSlot(_SLOT("worst"), _SLOT("has_worst"), int)
    _late = Slot(_SLOT("late"), int)
    _lost = Slot(_SLOT("lost"), int)
    _ok = Slot(_SLOT("ok"), int)

    def __init__(
        self,
        n: int,
        *,
        log: FaultLog | None = None,
        depth: int = 32,
        expected: int = 0,
        excess: int = 2,
        confirm: int = 20,
        tol: float = 1e-7,
        tolerated: int = 0,
        jit: bool | None = None,
    ):
        self.n = int(n)
        self.tolerated = int(tolerated)
        self.log = log if log is not None else FaultLog()
        self.depth = int(depth)
        self.expected = int(expected)
        self.excess = int(excess)
        self.confirm = int(confirm)
        self.tol = float(tol)
        self._st = np.zeros(len(LATENCY_SLOTS))
        for name in ("depth", "expected", "excess", "tol"):
            self._st[_SLOT(name)] = getattr(self, name)
        self._st[_SLOT("every")] = self.EVERY
        self._sent = np.zeros((self.depth, self.n))
        self._count = 0
        self._head = -1
        self.lag = None
        self.worst = None
        self._tick = 0
        self._late = 0
        self._lost = 0
        self._ok = 0
        self._jit = kernels.resolve(jit)

    def sent(self, q_ref: np.ndarray) -> None:
        """Record the command just sent."""
        self._head = (self._head + 1) % self.depth
        self._sent[self._head] = q_ref
        self._count += 1

    #: the echo is compared every this many ticks
    EVERY = 5

    @property
    def beyond_margin(self) -> bool:
        """The delay exceeds what the regulator stands (``expected + tolerated``): the largest
        lag measured since the delay was detected (a still robot sends near-identical commands,
        and the echo then matches a newer one than the one applied), until it clears."""
        return self.worst is not None and self.worst > self.expected + self.tolerated

    def update(self, t: float, echo: np.ndarray | None) -> int | None:
        """Compare the held reference ``echo`` with the history (every `EVERY` ticks); returns
        the lag [ticks] of the last comparison, or None."""
        self._tick += 1
        if echo is None or self._count == 0 or self._tick % self.EVERY:
            return self.lag
        echo = np.asarray(echo, dtype=float)
        if echo.shape != (self.n,):
            return None
        k = min(self._count, self.depth)
        if self._jit and echo.dtype == np.float64:
            j = echo_lag(self._sent, self._head, k, echo, self.tol)
            return self._judge(t, None if j < 0 else j, k)
        lag = None
        newest = self._sent[self._head]
        if np.array_equal(newest, echo) or float(np.max(np.abs(newest - echo))) <= self.tol:
            lag = 0
        else:
            order = (self._head - np.arange(k)) % self.depth
            diff = np.max(np.abs(self._sent[order] - echo), axis=1)
            hits = np.flatnonzero(diff <= self.tol)
            if hits.size:
                lag = int(hits[0])
        return self._judge(t, lag, k)

    def _judge(self, t: float, lag: int | None, k: int) -> int | None:
        """Report or clear the delay from this comparison's ``lag`` (``k`` commands searched)."""
        self.lag = lag
        every = self.EVERY
        if lag is None:
            self._lost += every
            self._late = 0
            if self._lost >= self.confirm and self._count > self.depth:
                self.log.report(t, "command_mismatch", "command",
                                f"the servos hold a reference not sent in the last {k} ticks",
                                "none (reported)")
        elif lag >= self.expected + self.excess:
            self._lost = 0
            self._late += every
            if self._late >= self.confirm:
                self.worst = lag if self.worst is None else max(self.worst, lag)
                fallback = DELAY_FALLBACK if self.beyond_margin else (
                    f"none: within the ZMP regulator's delay margin ({self.tolerated} ticks "
                    f"beyond the nominal {self.expected})")
                self.log.report(t, "control_delay", "command",
                                f"commands applied {lag} ticks late (expected {self.expected})",
                                fallback)
        else:
            self._late = self._lost = 0
        if lag is not None and lag < self.expected + self.excess:
            self._ok += every
            if self._ok >= 200:
                self.worst = None
                self.log.clear(t, "control_delay", "command")
                self.log.clear(t, "command_mismatch", "command")
        else:
            self._ok = 0
        return lag

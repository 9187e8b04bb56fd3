"""The supervisor's checks after the controller's tick in one compiled call (numba,
`wbc.kernels`): `post_tick`, on the supervisor's packed state (`LAYOUT`).

`wbc.controller.safety.SafetySupervisor` keeps the state of its limit-cycle monitor, its
latency monitor's ring position and its fall detector's tick counter in one float array, each
monitor's ``_st`` a view of its part (`wbc.sensing.state.rebind`), so that one call with few
arguments does what their separate methods do (the NumPy and Python references, which the
supervisor runs whenever the call does not apply and which the tests compare with it):
the command check (`copy_finite`), `LimitCycleMonitor.update` (`limit_cycle_tick`), the fall
detector's tick count (`FallDetector.update` between its checks) and `LatencyMonitor.sent`.
What needs a report or a geometric check is returned as flags for the caller's Python.
"""

from __future__ import annotations

from wbc.kernels import njit
from wbc.sensing.compiled import LATENCY_SLOTS, LC_SLOTS, copy_finite, limit_cycle_tick

__all__ = ["FALL_SLOTS", "LAYOUT", "POST_FALL_CHECK", "POST_LC_CLEAR", "POST_LC_OPEN",
           "SIZE", "offsets", "post_tick"]

#: the slots of `FallDetector`'s state array: its tick count, how many ticks between checks
FALL_SLOTS = ("tick", "every")

#: the parts of the supervisor's packed state, in order: (name, size)
LAYOUT = (("limit_cycle", len(LC_SLOTS)), ("latency", len(LATENCY_SLOTS)),
          ("fall", len(FALL_SLOTS)))
SIZE = sum(size for _, size in LAYOUT)


def offsets() -> dict[str, slice]:
    """Each part's slice of the packed state (`LAYOUT`)."""
    out, o = {}, 0
    for name, size in LAYOUT:
        out[name] = slice(o, o + size)
        o += size
    return out


_LC = offsets()["limit_cycle"]
_LC0, _LC1 = _LC.start, _LC.stop
_LAT0 = offsets()["latency"].start
_HEAD = _LAT0 + LATENCY_SLOTS.index("head")
_COUNT = _LAT0 + LATENCY_SLOTS.index("count")
_DEPTH = _LAT0 + LATENCY_SLOTS.index("depth")
_FALL0 = offsets()["fall"].start
_TICK = _FALL0 + FALL_SLOTS.index("tick")
_EVERY = _FALL0 + FALL_SLOTS.index("every")

#: `post_tick`'s flags: the limit cycle opens, clears; the fall detector's check is due
POST_LC_OPEN, POST_LC_CLEAR, POST_FALL_CHECK = 2, 4, 8


@njit
def post_tick(S, q_ref, dst, sent, zl, zr, left_valid, right_valid, w_left, w_right):
    """After the controller's tick: ``dst[:] = q_ref`` when finite (`copy_finite`), the limit
    cycle monitor on the measurement (each foot's ZMP ``zl``, ``zr``, validity, load [N]),
    the fall detector's tick count, and ``dst`` into the latency ring ``sent``. Returns 0
    when ``q_ref`` was not copied (nothing else done: the caller's reference path runs), else
    1 with the flags `POST_LC_OPEN`, `POST_LC_CLEAR`, `POST_FALL_CHECK`."""
    if copy_finite(q_ref, dst) != 1:
        return 0
    code = 1
    lc = limit_cycle_tick(S[_LC0:_LC1], zl, zr, left_valid, right_valid, w_left, w_right)
    if lc == 1:
        code |= POST_LC_OPEN
    elif lc == 2:
        code |= POST_LC_CLEAR
    tick = S[_TICK] + 1.0
    S[_TICK] = tick
    if tick % S[_EVERY] == 0.0:
        code |= POST_FALL_CHECK
    depth = int(S[_DEPTH])
    head = (int(S[_HEAD]) + 1) % depth
    S[_HEAD] = head
    for i in range(dst.shape[0]):
        sent[head, i] = dst[i]
    S[_COUNT] += 1.0
    return code

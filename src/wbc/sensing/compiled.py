"""Compiled per-tick arithmetic of the supervisor's sensing monitors (numba, `wbc.kernels`).

Each kernel does what its NumPy or Python reference does, in the same order of operations
(bit for bit): `echo_lag` the history search of `LatencyMonitor.update`, `limit_cycle_track`
the filters of `LimitCycleMonitor.update`. They save the per-call overhead of the dozen small
NumPy calls or Python method calls a tick costs otherwise.
"""

from __future__ import annotations

import math

from wbc.kernels import njit

__all__ = ["echo_lag", "limit_cycle_track"]


@njit
def echo_lag(sent, head, k, echo, tol):
    """How many ticks back in the ring ``sent`` (depth, n), newest at ``head``, the command
    equal to ``echo`` within ``tol`` (each joint) was sent, among the ``k`` newest; -1: none.

    The newest also matches when exactly equal (infinities included, as ``np.array_equal``);
    a NaN difference never matches (as ``np.max`` propagates it)."""
    depth, n = sent.shape
    for j in range(k):
        row = (head - j) % depth
        worst = 0.0
        equal = True
        nan = False
        for i in range(n):
            a = sent[row, i]
            b = echo[i]
            if a != b:
                equal = False
            d = abs(a - b)
            if d > worst:
                worst = d
            elif d != d:
                nan = True
        if (j == 0 and equal) or (not nan and worst <= tol):
            return j
    return -1


@njit
def _track(slow, ms, i, x, a, b):
    if not math.isfinite(x):
        return
    s = slow[i]
    if s != s:  # first sample: no transient
        slow[i] = x
        return
    s += a * (x - s)
    slow[i] = s
    fast = x - s
    ms[i] += b * (fast * fast - ms[i])


@njit
def _drop(slow, ms, i, b):
    slow[i] = math.nan
    ms[i] -= b * ms[i]


@njit
def limit_cycle_track(slow, ms, zl, zr, use_l, use_r, w_diff, watch_loads, a, b, zmp2, load2):
    """One tick of `LimitCycleMonitor.update`'s filters on its state ``slow``, ``ms`` (5,):
    each foot's ZMP ``zl``, ``zr`` (2,) where ``use_l``/``use_r``, the load difference
    ``w_diff`` when ``watch_loads``; returns the level (1: the threshold)."""
    if use_l:
        _track(slow, ms, 0, zl[0], a, b)
        _track(slow, ms, 1, zl[1], a, b)
    else:
        _drop(slow, ms, 0, b)
        _drop(slow, ms, 1, b)
    if use_r:
        _track(slow, ms, 2, zr[0], a, b)
        _track(slow, ms, 3, zr[1], a, b)
    else:
        _drop(slow, ms, 2, b)
        _drop(slow, ms, 3, b)
    if watch_loads:
        _track(slow, ms, 4, w_diff, a, b)
    else:
        _drop(slow, ms, 4, b)
    m = ms[0]
    for i in range(1, 4):
        if ms[i] > m:
            m = ms[i]
    level = m / zmp2
    other = ms[4] / load2
    if other > level:
        level = other
    return level

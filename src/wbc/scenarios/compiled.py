"""Compiled per-tick arithmetic of `wbc.scenarios.runner` (numba, `wbc.kernels`), each bit for
bit its NumPy reference: `positive_sum` a foot's load in the log row."""

from __future__ import annotations

from wbc.kernels import njit

__all__ = ["PAIRWISE_FROM", "positive_sum"]

#: NumPy sums this many elements or more pairwise (eight accumulators), fewer left to right:
#: `positive_sum` is its equal only below
PAIRWISE_FROM = 8


@njit
def positive_sum(f):
    """``np.maximum(f, 0.0).sum()`` of a 1-D ``f`` of fewer than `PAIRWISE_FROM` elements:
    left to right from 0, a NaN passed on."""
    s = 0.0
    for i in range(f.shape[0]):
        v = f[i]
        s += 0.0 if v < 0.0 else v
    return s

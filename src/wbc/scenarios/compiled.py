"""Compiled per-tick arithmetic of `wbc.scenarios.runner` (numba, `wbc.kernels`), each bit for
bit its NumPy reference: `record_tick` the run's per-tick record (the command check, the error
norms, each foot's ZMP), `positive_sum` a foot's load in the log row.

The norms are ``sqrt(e.dot(e))`` (what ``np.linalg.norm`` computes): NumPy's ``dot`` goes
through BLAS, whose short vectors are summed left to right with or without fused
multiply-adds depending on the kernel the BLAS picked for the CPU; `norm_mode` finds which by
comparing with NumPy once, and the runner takes the compiled record only when one matches.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from wbc.controller.compiled import command_check
from wbc.kernels import HAVE_NUMBA, njit

__all__ = ["LOG_ROW_COLS", "PAIRWISE_FROM", "REC_COLUMNS", "log_row", "norm_mode", "positive_sum",
           "record_tick", "record_tick_shared", "shared_zmp_buffer"]

#: NumPy sums this many elements or more pairwise (eight accumulators), fewer left to right:
#: `positive_sum` is its equal only below
PAIRWISE_FROM = 8

#: the columns of the run's per-tick record (`record_tick`): time [s], the tick and the
#: controller [µs], the CoM error, the feet position and orientation errors, the weighted ZMP
#: error (x, y) and whether it was valid, each foot's ZMP in its sole frame (NaN: not valid)
REC_COLUMNS = ("time", "tick_us", "ctrl_us", "com_err", "feet_pos", "feet_ori", "zmp_ex", "zmp_ey",
               "zmp_valid", "zmp_left_x", "zmp_left_y", "zmp_right_x", "zmp_right_y")

#: `log_row`'s integer array ``cols``: the joints, where the log row's runs of columns start
#: (the measured joints, the commands, the CoM, its reference, its error, the left ZMP, the
#: push), and where the supervisor's packed state holds the clock's elapsed time, the fall
#: detector's tilt and its CoM outside the polygon
LOG_ROW_COLS = ("n", "q", "qref", "com", "com_ref", "com_err", "zmp_left", "push", "s_elapsed",
                "s_tilt", "s_com_outside")

if HAVE_NUMBA:
    from numba import types
    from numba.extending import intrinsic

    @intrinsic
    def _fma(typingctx, a, b, c):
        """``a · b + c`` rounded once (LLVM's fma)."""
        sig = types.float64(types.float64, types.float64, types.float64)

        def codegen(context, builder, signature, args):
            return builder.fma(*args)

        return sig, codegen
else:  # pragma: no cover - without numba nothing compiled runs
    def _fma(a: float, b: float, c: float) -> float:
        return a * b + c


@njit
def positive_sum(f):
    """``np.maximum(f, 0.0).sum()`` of a 1-D ``f`` of fewer than `PAIRWISE_FROM` elements:
    left to right from 0, a NaN passed on."""
    s = 0.0
    for i in range(f.shape[0]):
        v = f[i]
        s += 0.0 if v < 0.0 else v
    return s


@njit
def _norm(x, i0, i1, fused):
    """``sqrt(x[i0:i1].dot(x[i0:i1]))`` summed left to right, with fused multiply-adds or not."""
    s = 0.0
    for i in range(i0, i1):
        v = x[i]
        s = _fma(v, v, s) if fused else s + v * v
    return math.sqrt(s)


@njit
def record_tick(rec, k, t, tick_us, ctrl_us, q_ref, cmd, tol, com_e, feet_e, has_zmp, ze, zl, zr,
                valid, left_valid, right_valid, fused):
    """Row ``k`` of the run's record ``rec`` (`REC_COLUMNS`) and the command check
    (`wbc.controller.compiled.command_check` with ``cmd``'s rows: lower, upper, max step, the previous
    command, which becomes ``q_ref``). ``has_zmp`` False: no ZMP measurement (its columns stay
    as they are). Returns ``(finite, bad, com_err, feet_pos_err, feet_ori_err)``."""
    finite, bad = command_check(q_ref, cmd[3], cmd[0], cmd[1], cmd[2], tol)
    r = rec[k]
    r[0] = t
    r[1] = tick_us
    r[2] = ctrl_us
    ce = _norm(com_e, 0, com_e.shape[0], fused)
    fp = _norm(feet_e, 0, 3, fused)
    fo = _norm(feet_e, 3, 6, fused)
    r[3] = ce
    r[4] = fp
    r[5] = fo
    if has_zmp:
        r[6] = ze[0]
        r[7] = ze[1]
        r[8] = 1.0 if valid else 0.0
        r[9] = zl[0] if left_valid else math.nan
        r[10] = zl[1] if left_valid else math.nan
        r[11] = zr[0] if right_valid else math.nan
        r[12] = zr[1] if right_valid else math.nan
    return finite, bad, ce, fp, fo


@njit
def record_tick_shared(rec, k, t, tick_us, ctrl_us, q_ref, cmd, com_e, feet_e, z, flags):
    """`record_tick` with fewer arguments: the tolerance and the norms' mode in ``cmd``'s
    fifth row (``[tol, fused, ...]``), the measurement as its buffer ``z`` (9,) (each foot's
    ZMP at 0 and 3, the weighted error at 7: `shared_zmp_buffer`) and its flags ``flags``
    (valid + 2 left valid + 4 right valid)."""
    return record_tick(rec, k, t, tick_us, ctrl_us, q_ref, cmd, cmd[4, 0], com_e, feet_e, True,
                       z[7:9], z[0:2], z[3:5], flags & 1 != 0, flags & 2 != 0, flags & 4 != 0,
                       cmd[4, 1] != 0.0)


def shared_zmp_buffer(zmp) -> np.ndarray | None:
    """The (9,) float buffer whose elements 0-1, 3-4, 7-8 are ``zmp``'s left and right ZMP and
    its error (the estimator's shared measurement, `wbc.sensing.zmp.ZmpEstimator.update_shared`),
    or None when its arrays are not such views (`record_tick_shared` needs them)."""
    base = getattr(zmp.error, "base", None)
    if not (type(base) is np.ndarray and base.shape == (9,) and base.dtype == np.float64
            and base.flags.c_contiguous):
        return None
    start = base.__array_interface__["data"][0]
    for a, o in ((zmp.zmp_left, 0), (zmp.zmp_right, 3), (zmp.error, 7)):
        if not (type(a) is np.ndarray and a.base is base and a.shape == (2,) and a.strides == (8,)
                and a.__array_interface__["data"][0] == start + 8 * o):
            return None
    return base


@njit
def log_row(row, cols, rec, k, q, q_ref, com, com_ref, inj, fl, fr, S, has_zmp, w_left, w_right,
            alpha):
    """What the run writes into a log row from arrays (`wbc.scenarios.runner`; ``cols``:
    `LOG_ROW_COLS`): the time and errors of the record's row ``k``, the joints, the commands,
    the CoM and its reference, the CoM injection ``inj``, with ``has_zmp`` the record's ZMP
    columns and the loads ``w_left``, ``w_right``, ``alpha``; each foot's load in the readings
    ``fl``, ``fr`` (`positive_sum`: fewer than `PAIRWISE_FROM` each), the tick's elapsed time
    [ms], the fall detector's tilt and CoM outside from the supervisor's packed state ``S``.
    The run's Python writes the rest of the row first."""
    n = cols[0]
    r = rec[k]
    row[0] = r[0]
    o = cols[1]
    for i in range(n):
        row[o + i] = q[i]
    o = cols[2]
    for i in range(n):
        row[o + i] = q_ref[i]
    o = cols[3]
    for i in range(3):
        row[o + i] = com[i]
    o = cols[4]
    for i in range(3):
        row[o + i] = com_ref[i]
    o = cols[5]
    row[o] = r[3]
    row[o + 1] = inj[0]
    row[o + 2] = inj[1]
    row[o + 3] = r[4]
    row[o + 4] = r[5]
    if has_zmp:
        o = cols[6]
        row[o] = r[9]
        row[o + 1] = r[10]
        row[o + 2] = r[11]
        row[o + 3] = r[12]
        row[o + 4] = w_left
        row[o + 5] = w_right
        row[o + 6] = alpha
        row[o + 7] = r[6]
        row[o + 8] = r[7]
        row[o + 9] = r[8]
    o = cols[7]
    row[o + 6] = 1000.0 * S[cols[8]]
    row[o + 7] = positive_sum(fl)
    row[o + 8] = positive_sum(fr)
    row[o + 13] = S[cols[9]]
    row[o + 14] = S[cols[10]]


@cache
def norm_mode() -> bool | None:
    """Whether NumPy's ``dot`` of 3-vectors sums with fused multiply-adds (True) or without
    (False), compared on random vectors; None when neither matches (the runner's record then
    stays on its NumPy path)."""
    x = np.random.default_rng(11).standard_normal((256, 6)) * np.array([1e-3, 1.0, 1e3, 1, 1, 1])
    for fused in (True, False):
        if all(_norm(v, 0, 3, fused) == math.sqrt(v[:3].dot(v[:3]))
               and _norm(v, 3, 6, fused) == math.sqrt(v[3:].dot(v[3:])) for v in x):
            return fused
    return None

"""The compiled (numba) recursive solver: any stack in one call, the range lock inside.

The same recursion as :func:`wbc.solver.recursive.solve_recursive` (its NumPy reference, with
explicit n × n projectors), without the projectors: the projected Jacobians J̃_i and their exact
pseudo-inverses (transposed) are stacked, J_k P_{k-1} = J_k − (J_k [J̃_1^† …]) [J̃_1; …] and
P_{K-1} v = v − [J̃_1^† …] ([J̃_1; …] v). The pseudo-inverse of each level goes through a
Cholesky solve of the m × m Gram matrix when no direction is in the damping zone, else a Jacobi
eigen-decomposition of it.

The stack comes in as one contiguous array of task rows ``J`` (R × n), their errors ``e`` (R,)
and row offsets (level k is rows ``offsets[k]:offsets[k + 1]``), then an optional identity
(joint-space) level: any number of levels, one call. :func:`solve_stack` also runs the range
lock (joints the step drives out of their range held at it by a level above all tasks).
:func:`solve_levels` is the same call for the tasks' own arrays, a tuple of Jacobians and one
of errors: it stacks them into the rows and offsets, then runs :func:`solve_stack` (numba
compiles it once per tuple length; the copy costs less than NumPy's ``concatenate`` calls).

The level kernels are compiled with sums re-associated (``fastmath`` "reassoc" and
"contract" only: no NaN/inf assumptions, so every finiteness check holds), which lets the
dot products vectorise: rounding moves by ≈ 1e-16 relative, far inside the 1e-10 the tests
require against the reference, and a 16-row posture level costs about half.

The kernels return a status instead of raising: 1 on anything non-finite or so extreme that
the reference rescales it; the caller then redoes the solve with the reference, which raises
the documented errors or rescales.
"""

from __future__ import annotations

import math

import numpy as np

from wbc import kernels
from wbc.kernels import njit
from wbc.solver.rank import pinv_t_deficient

_njit_sums = kernels.compile_with(error_model="numpy", fastmath={"reassoc", "contract"})
"""``njit`` with sums re-associated (vectorised dot products), no NaN/inf assumptions."""

__all__ = ["ACTIVATION_MIN", "RANGE_TOL", "fade_activation", "fade_finish", "solve_levels",
           "solve_stack"]

RANGE_TOL = 1e-7
"""[rad] A step that leaves a joint's range by at most this is rounding (a task holding the
joint at its limit lands 1e-16 beyond it half the time; in the weighted stack of the
joint-limit fade, whose columns are scaled down to 1e-3, the compiled solve and the NumPy
reference differ by up to ≈ 1e-8): it is set onto the limit instead of holding the joint by
a lock level and solving again. A change of the command of at most 1e-7 rad, a thousandth of
the HOAP-3 encoders' step."""

ACTIVATION_MIN = 0.001
"""A joint-limit activation below this weighs 0 in the fade (its column is gone): a joint the
tasks need has y = Δq / a, and weights of 1e-5 made the weighted stack so ill-conditioned that
the compiled solve and the NumPy reference parted (3e-7 rad). Dropping a column of weight
below 1e-3 moves the step by under a milliradian (a σ ≤ 1e-3 is deep in the damping zone:
step ≈ a (a σ / λ²) e); 1e-2 moved it by the speed limit (a pelvis row, σ ≈ 1, is exact again
at a = ε = 0.01)."""

_SV_RTOL2 = 1e-20  # (1e-10)²: pseudoinverse._SV_RTOL squared
_PROJ_RTOL = 1e-10  # recursive._PROJ_RTOL
_SAFE_LO = 1e-100
_SAFE_HI = 1e100


@njit
def _jacobi_eigenvectors(A, V):
    """Eigenvectors (columns of V) of the small symmetric matrix A (destroyed): cyclic Jacobi.

    Each rotation zeroes its pivot exactly (and updates only the rows/columns p, q it
    touches); pivots below 1e-18 of the matrix norm are left alone and the sweeps stop when
    one rotates nothing (convergence is quadratic: a handful of sweeps for m ≤ 6). Backward
    stable, like LAPACK's eigh. Returns the number of sweeps.
    """
    m = A.shape[0]
    norm2 = 0.0
    for i in range(m):
        for j in range(m):
            V[i, j] = 1.0 if i == j else 0.0
            norm2 += A[i, j] * A[i, j]
    tiny = 1e-36 * norm2
    sweeps = 0
    for _sweep in range(100):
        sweeps += 1
        rotated = False
        for p in range(m - 1):
            for q in range(p + 1, m):
                apq = A[p, q]
                if apq * apq <= tiny:
                    continue
                rotated = True
                theta = (A[q, q] - A[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                A[p, p] -= t * apq
                A[q, q] += t * apq
                A[p, q] = 0.0
                A[q, p] = 0.0
                for k in range(m):
                    if k != p and k != q:
                        akp = A[k, p]
                        akq = A[k, q]
                        x = c * akp - s * akq
                        y = s * akp + c * akq
                        A[k, p] = x
                        A[p, k] = x
                        A[k, q] = y
                        A[q, k] = y
                    vkp = V[k, p]
                    vkq = V[k, q]
                    V[k, p] = c * vkp - s * vkq
                    V[k, q] = s * vkp + c * vkq
        if not rotated:
            break
    return sweeps


_COND2 = 1e-4
"""Cholesky path only while σ_min² > 1e-4 trace(G), i.e. κ(J̃) ≲ 100 √m: its error, eps·κ², then
stays ≈ 1e-11 relative, as accurate as the eigen path needs to be."""


@_njit_sums
def _pinv_t_cholesky(Jt, damping, threshold, tol, Jpt, G, L):
    """(J̃⁺)ᵀ = G⁻¹ J̃ into Jpt when every singular value of J̃ is certainly outside the damping
    zone and the rank tolerances (then each weight is exactly 1/σ²) and J̃ is well
    conditioned; the proof is a Cholesky factorisation of G − c² I, c² = max(ε², tol²,
    1e-4 trace G). Returns False (nothing written but L) when it does not apply."""
    m, n = Jt.shape
    trace = 0.0
    for i in range(m):
        trace += G[i, i]
    cut2 = _COND2 * trace
    if damping > 0.0 and threshold > 0.0:
        cut2 = max(cut2, threshold * threshold)
    cut2 = max(cut2, tol * tol)
    for shift in (cut2, 0.0):  # factor G − c² I (the test), then G itself
        for j in range(m):
            d = G[j, j] - shift
            for k in range(j):
                d -= L[j, k] * L[j, k]
            if not d > 0.0:
                return False
            d = math.sqrt(d)
            L[j, j] = d
            for i in range(j + 1, m):
                s = G[i, j]
                for k in range(j):
                    s -= L[i, k] * L[j, k]
                L[i, j] = s / d
    # L Lᵀ X = J̃, row by row (contiguous inner loops over the n columns)
    for i in range(m):
        inv = 1.0 / L[i, i]
        for k in range(n):
            Jpt[i, k] = Jt[i, k]
        for j in range(i):
            lij = L[i, j]
            for k in range(n):
                Jpt[i, k] -= lij * Jpt[j, k]
        for k in range(n):
            Jpt[i, k] *= inv
    for i in range(m - 1, -1, -1):
        inv = 1.0 / L[i, i]
        for j in range(i + 1, m):
            lji = L[j, i]
            for k in range(n):
                Jpt[i, k] -= lji * Jpt[j, k]
        for k in range(n):
            Jpt[i, k] *= inv
    return True


@njit
def _combine(U, G, W, out):
    """out = U diag(G[:, 0]) W (m, n): a pseudo-inverse (transposed) from its weights."""
    m, n = out.shape
    for j in range(m):
        for k in range(n):
            out[j, k] = 0.0
    for i in range(m):
        w = G[i, 0]
        if w == 0.0:
            continue
        for j in range(m):
            uw = U[j, i] * w
            if uw == 0.0:
                continue
            for k in range(n):
                out[j, k] += uw * W[i, k]


@_njit_sums
def _pinv_t(Jt, damping, threshold, tol, Jpt, Jpd, G, U, W):
    """(J̃^†)ᵀ, exact, into Jpt (m, n) and (J̃⁺)ᵀ, damped, into Jpd for a finite, non-extreme
    J̃ (m, n): ``pseudoinverse._pinv_pair_t`` with c = 1 (through Cholesky when no direction
    is damped, else a Jacobi eigen-decomposition of G = J̃ J̃ᵀ). Returns False when no
    direction is damped: the two are then equal and only Jpt is written. G, U (m, m) and W
    (m, n) are scratch."""
    m, n = Jt.shape
    for i in range(m):
        for j in range(i, m):
            s = 0.0
            for k in range(n):
                s += Jt[i, k] * Jt[j, k]
            G[i, j] = s
            G[j, i] = s
    if _pinv_t_cholesky(Jt, damping, threshold, tol, Jpt, G, U):
        return False
    if m > 2 and pinv_t_deficient(Jt, damping, threshold, tol, _COND2, Jpt, Jpd, G, U, W):
        return False
    for i in range(m):  # the Gram matrix again (the test above used it as scratch)
        for j in range(i, m):
            s = 0.0
            for k in range(n):
                s += Jt[i, k] * Jt[j, k]
            G[i, j] = s
            G[j, i] = s
    _jacobi_eigenvectors(G, U)
    xmax = 0.0
    for i in range(m):  # W = Uᵀ J̃, row norms² = σ_i²
        for k in range(n):
            W[i, k] = 0.0
        for j in range(m):
            u = U[j, i]
            for k in range(n):
                W[i, k] += u * Jt[j, k]
        x = 0.0
        for k in range(n):
            x += W[i, k] * W[i, k]
        G[i, 0] = x
        if x > xmax:
            xmax = x
    floor = _SV_RTOL2 * xmax
    damped = damping > 0.0 and threshold > 0.0
    lam2 = damping * damping
    any_damped = False
    for i in range(m):  # exact weights into G[:, 0], damped ones into Jpd[:, 0] for now
        x = G[i, 0]
        w = 0.0
        wd = 0.0
        if x > floor:
            sig = math.sqrt(x)
            if sig > tol:
                den = x
                if den > 0.0:
                    w = 1.0 / den
                if damped and sig < threshold:
                    r = sig / threshold
                    den += lam2 * (1.0 - r * r)
                    any_damped = True
                if den > 0.0:
                    wd = 1.0 / den
        G[i, 0] = w
        Jpd[i, 0] = wd
    _combine(U, G, W, Jpt)
    if not any_damped:
        return False
    for i in range(m):
        G[i, 0] = Jpd[i, 0]
    _combine(U, G, W, Jpd)
    return True


@njit
def _unit_column(J, i):
    """The column of the one non-zero entry of row i of a selection matrix."""
    for k in range(J.shape[1]):
        if J[i, k] != 0.0:
            return k
    return 0


@_njit_sums
def solve_level(J, e, r, Jt_all, Jpt_all, dq, damping, threshold, rank_tol, work):
    """One task level of ``RecursiveSolver`` (rows r..r+m of the stacked buffers).

    J̃ = J − (J [J̃_1^† …]) [J̃_1; …]; its exact pseudo-inverse (rank-thresholded, for the
    projectors of the lower levels) goes into the stack, its damped one only makes the step
    Δq += J̃⁺ (e − J Δq) (see ``wbc.solver.recursive``). ``work`` (≥ m·(r + 2m + 2n) + 1) is
    scratch. Returns 0, or 1 when anything is not finite or so extreme that the NumPy path
    would rescale (the caller then redoes the solve there).
    """
    m, n = J.shape
    scale = 0.0
    select = True  # every row a unit selection row (a posture task's): J x = x[column]
    for i in range(m):
        ones = 0
        for k in range(n):
            v = J[i, k]
            a = abs(v)
            if a > scale:
                scale = a
            if v != 0.0:
                ones += 1 if v == 1.0 else 2
        if ones != 1:
            select = False
        if not math.isfinite(e[i]):
            return 1
    if not math.isfinite(scale):
        return 1
    Jt = Jt_all[r : r + m]
    Jpt = Jpt_all[r : r + m]
    if r > 0:
        A = work[: m * r].reshape((m, r))  # A = J [J̃^† …] (m, r)
        for i in range(m):
            if select:  # the sum below is exactly this one term: the same values
                c = _unit_column(J, i)
                for j in range(r):
                    A[i, j] = Jpt_all[j, c]
                continue
            for j in range(r):
                s = 0.0
                for k in range(n):
                    s += J[i, k] * Jpt_all[j, k]
                A[i, j] = s
        jscale = 0.0
        for i in range(m):
            for k in range(n):
                Jt[i, k] = J[i, k]
            for j in range(r):
                a = A[i, j]
                for k in range(n):
                    Jt[i, k] -= a * Jt_all[j, k]
            for k in range(n):
                a = abs(Jt[i, k])
                if a > jscale:
                    jscale = a
        if not math.isfinite(jscale):
            return 1
    else:
        for i in range(m):
            for k in range(n):
                Jt[i, k] = J[i, k]
        jscale = scale
    step = Jpt  # the damped (J̃⁺)ᵀ: the exact one unless a direction is damped
    if jscale == 0.0:
        for i in range(m):
            for k in range(n):
                Jpt[i, k] = 0.0
    else:
        if not (_SAFE_LO < jscale < _SAFE_HI):
            return 1
        tol = max(rank_tol, _PROJ_RTOL * scale)
        o = m * r
        G = work[o : o + m * m].reshape((m, m))
        o += m * m
        U = work[o : o + m * m].reshape((m, m))
        o += m * m
        W = work[o : o + m * n].reshape((m, n))
        o += m * n
        Jpd = work[o : o + m * n].reshape((m, n))
        if _pinv_t(Jt, damping, threshold, tol, Jpt, Jpd, G, U, W):
            step = Jpd
    res = work[: m]  # e − J Δq (A, G are no longer needed; Jpd lies beyond them)
    for i in range(m):
        if select:
            res[i] = e[i] - dq[_unit_column(J, i)]
            continue
        s = 0.0
        for k in range(n):
            s += J[i, k] * dq[k]
        res[i] = e[i] - s
    for i in range(m):
        x = res[i]
        for k in range(n):
            dq[k] += step[i, k] * x
    for k in range(n):
        if not math.isfinite(dq[k]):
            return 1
    return 0


@_njit_sums
def solve_identity(e, r, Jt_all, Jpt_all, dq, work):
    """The joint-space (identity) last level: Δq += P (e − Δq), P v = v − J̃⁺ᵀ-stack (J̃ v)."""
    n = dq.shape[0]
    for k in range(n):
        if not math.isfinite(e[k]):
            return 1
    v = work[:n]
    for k in range(n):
        v[k] = e[k] - dq[k]
    if r > 0:
        y = work[n : n + r]
        for j in range(r):
            s = 0.0
            for k in range(n):
                s += Jt_all[j, k] * v[k]
            y[j] = s
        for j in range(r):
            x = y[j]
            for k in range(n):
                v[k] -= Jpt_all[j, k] * x
    for k in range(n):
        dq[k] += v[k]
        if not math.isfinite(dq[k]):
            return 1
    return 0


@njit
def solve_stack(J, e, offsets, e_id, has_identity, state, rows, damping, threshold, rank_tol,
                in_range, q, lower, upper, lock):
    """Solve a stack (Δq into ``state[:n]``); returns (status, joints held).

    ``state`` is [Δq (n) | J̃ stack (rows × n) | J̃⁺ᵀ stack (rows × n) | scratch]; the levels:
    each task level of (J, e, offsets), then the identity level (error ``e_id``) if
    ``has_identity``.

    With ``in_range``: while ``q + Δq`` leaves ``[lower, upper]`` by more than ``RANGE_TOL``
    (up to three times), hold the joints that leave it (and those already held) at
    ``clip(q + Δq)`` by a selection level above all tasks and solve again; then set the step
    of a joint not held that leaves the range by rounding only onto its limit (the loop of
    ``wbc.solver.recursive.solve_in_range``, the same decisions). ``rows`` must then leave
    room for n lock rows above the task rows; ``lock`` (≥ n² + 2n) is scratch. Returns (0,
    held), or (1, 0) when a solve needs the reference (the caller redoes it all).
    """
    n = J.shape[1]
    lock_J = lock[: n * n].reshape((n, n))
    lock_e = lock[n * n : n * n + n]
    held = lock[n * n + n : n * n + 2 * n]  # 1.0: held at the range limit
    dq = state[:n]
    Jt = state[n : n + rows * n].reshape((rows, n))
    Jpt = state[n + rows * n : n + 2 * rows * n].reshape((rows, n))
    work = state[n + 2 * rows * n :]
    nheld = np.int64(0)  # not literals (numba would compile solve_level for them too)
    for i in range(n):
        held[i] = 0.0
    tol = RANGE_TOL
    for attempt in range(4):  # the solve, then up to three with the lock level
        # Δq from zero: the lock level (nheld rows; k = -1), each task level, the identity.
        # (One function, not a kernel per loop: each compiled call is optimised and turned
        # into machine code again in every caller it is linked into.)
        dq[:] = 0.0
        r = np.int64(0)
        for k in range(-1, offsets.shape[0] - 1):
            if k < 0:
                Jk = lock_J[:nheld]
                ek = lock_e[:nheld]
            else:
                Jk = J[offsets[k] : offsets[k + 1]]
                ek = e[offsets[k] : offsets[k + 1]]
            if Jk.shape[0] == 0:
                continue
            if solve_level(Jk, ek, r, Jt, Jpt, dq, damping, threshold, rank_tol, work):
                return 1, 0
            r += Jk.shape[0]
        if has_identity and solve_identity(e_id, r, Jt, Jpt, dq, work):
            return 1, 0
        if not in_range or attempt == 3:
            break
        count = 0
        changed = False
        for i in range(n):
            x = q[i] + dq[i]
            if x < lower[i] - tol or x > upper[i] + tol or held[i] != 0.0:
                count += 1
                if held[i] == 0.0:
                    changed = True
        if count == 0 or (nheld > 0 and not changed):
            break
        row = 0
        for i in range(n):  # the selection level, from this Δq (before the solve rewrites it)
            x = q[i] + dq[i]
            if x < lower[i] - tol or x > upper[i] + tol or held[i] != 0.0:
                held[i] = 1.0
                for j in range(n):
                    lock_J[row, j] = 0.0
                lock_J[row, i] = 1.0
                lock_e[row] = min(max(x, lower[i]), upper[i]) - q[i]
                row += 1
        nheld = count
    if not in_range:
        return 0, 0
    for i in range(n):  # a joint not held that the step leaves its range by rounding only
        if held[i] == 0.0:
            x = q[i] + dq[i]
            if lower[i] - tol <= x < lower[i]:
                dq[i] = lower[i] - q[i]
            elif upper[i] < x <= upper[i] + tol:
                dq[i] = upper[i] - q[i]
    return 0, nheld


@njit
def solve_levels(Js, es, J, e, offsets, e_id, has_identity, state, rows, damping, threshold,
                 rank_tol, in_range, q, lower, upper, lock):
    """:func:`solve_stack` for task levels given as a tuple of C-contiguous Jacobians ``Js``
    (m_k × n) and one of errors ``es`` (m_k,) (at least one level): they are copied into
    ``J``, ``e`` and ``offsets`` (room for every row and level) first."""
    r = 0
    offsets[0] = 0
    for k in range(len(Js)):
        Jk = Js[k]
        ek = es[k]
        for i in range(Jk.shape[0]):
            for c in range(Jk.shape[1]):
                J[r + i, c] = Jk[i, c]
            e[r + i] = ek[i]
        r += Jk.shape[0]
        offsets[k + 1] = r
    return solve_stack(J[:r], e[:r], offsets[: len(Js) + 1], e_id, has_identity, state, rows,
                       damping, threshold, rank_tol, in_range, q, lower, upper, lock)


@njit
def fade_activation(q, direction, lower, upper, margin, previous, rate, a, lo, hi):
    """The fade's activation of ``wbc.solver.recursive`` in one call: ``limit_activation``
    of the step ``direction``, risen by at most ``rate`` from ``previous`` (which it then
    becomes), into ``a``; the bounds of y (``_bounds_of_y``) into ``lo``, ``hi``. Returns
    min(a)."""
    n = q.shape[0]
    amin = 1.0
    for i in range(n):
        step = direction[i]
        if step < -RANGE_TOL:
            s = (q[i] - lower[i]) / margin
        elif step > RANGE_TOL:
            s = (upper[i] - q[i]) / margin
        else:
            s = 1.0
        s = min(max(s, 0.0), 1.0)
        x = s * s * (3.0 - 2.0 * s)
        x = min(x, previous[i] + rate)
        previous[i] = x
        if x < ACTIVATION_MIN:
            x = 0.0
        a[i] = x
        if x < amin:
            amin = x
        if x > 0.0:
            widen = RANGE_TOL * (1.0 / x - 1.0)
            lo[i] = q[i] + (lower[i] - q[i]) / x - widen
            hi[i] = q[i] + (upper[i] - q[i]) / x + widen
        else:
            lo[i] = -math.inf
            hi[i] = math.inf
    return amin


@njit
def fade_finish(dq, q, lower, upper, a):
    """Δq = a ⊙ y in place, then ``_onto_limits`` (a step out of range by rounding, or of a
    joint faded out entirely, set onto the limit)."""
    for i in range(dq.shape[0]):
        x = dq[i] * a[i]
        t = q[i] + x
        if t < lower[i] and (t >= lower[i] - RANGE_TOL or a[i] == 0.0):
            x = lower[i] - q[i]
        elif t > upper[i] and (t <= upper[i] + RANGE_TOL or a[i] == 0.0):
            x = upper[i] - q[i]
        dq[i] = x

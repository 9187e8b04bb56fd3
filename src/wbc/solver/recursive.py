"""Siciliano's recursive task-priority solver (method.md, "Solver").

For levels k = 1..K with Jacobian J_k (m_k×n) and error e_k (m_k,), P_0 = I, Δq_0 = 0:

    J̃_k  = J_k P_{k-1}
    Δq_k = Δq_{k-1} + J̃_k⁺ (e_k − J_k Δq_{k-1})        (⁺ damped)
    P_k  = P_{k-1} − J̃_k^† J̃_k                        (^† exact, rank-thresholded)

and for a joint-space (identity) level, which fills the remaining null space and must be last:

    Δq_K = Δq_{K-1} + P_{K-1} (e_K − Δq_{K-1}).

Errors are position errors (m, rad), so Δq is a joint displacement (rad). ``⁺`` is
:func:`wbc.solver.pseudoinverse.damped_pinv`; ``^†`` is the same function with ``damping=0``
(the Moore-Penrose pseudo-inverse, singular values at or below the rank threshold treated as
zero).

Two pseudo-inverses, after Chiaverini's singularity-robust task priority (1997): the damped
one only for the *step*, so that Δq stays bounded (‖J̃_k⁺‖ ≤ ``max_gain``) where a task nears a
singularity; the exact one for the *projector*. J̃_k^† J̃_k is the orthogonal projector onto the
row space of J̃_k, so every direction of J̃_k above the rank threshold leaves the null space
completely, damped or not, and P_k stays an exact orthogonal projector (symmetric, idempotent,
J_i P_k = 0 for i ≤ k) for any pattern of singular values.

Why: building P_k with the damped pseudo-inverse would remove a damped direction (σ < ε) only
partly — J̃⁺J̃ has the eigenvalue σ g(σ) = σ²/(σ² + λ(σ)²) < 1 there (0.60 for the CoM at the
HOAP-3 stance: σ_min of J_CoM is 0.034 m/rad, 0.021 after the feet's projection), so 0.4 of it
stays in P_k. A lower task with a Jacobian of its own then inverts that remnant and moves the
higher task along the very direction the higher task only partly uses: priority is lost (a
posture or hand task below the CoM wrecked the squat). With the exact projector priority is
kept even where a task is damped: the lower tasks cannot change J_i Δq at all (to first
order), the damped task only tracks more slowly along its weak direction. The price is the
usual one of task priority near a singularity: lower tasks lose that direction even though the
higher one barely uses it. (Only directions at or below the rank threshold stay in P_k.)

:func:`solve_recursive` is the plain reference with explicit n×n projectors;
:class:`RecursiveSolver` is the same math for the 1 kHz tick, with preallocated buffers and no
n×n matrix at all, compiled (``wbc.kernels``) or in NumPy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from wbc import kernels
from wbc.exceptions import InvalidReference, SolverError
from wbc.solver.pseudoinverse import (
    DEFAULT_DAMPING,
    DEFAULT_RANK_TOL,
    DEFAULT_THRESHOLD,
    _pinv_pair_t,
    check_damping_params,
    damped_pinv,
)

__all__ = ["RecursiveSolver", "SolveResult", "StackLevel", "solve_recursive"]

_PROJ_RTOL = 1e-10
"""Singular values of J̃_k below this fraction of max|J_k| are projection round-off: zero."""
_F64 = np.dtype(np.float64)
_NO_IDENTITY = np.zeros(0)
_NO_TASK_J = np.zeros((0, 1))  # placeholders for the unused levels of kernels.solve_in_range
_NO_TASK_E = np.zeros(0)


class StackLevel(NamedTuple):
    """One priority level: Jacobian (m×n, or None for the identity) and error (m,) or (n,)."""

    jacobian: np.ndarray | None
    error: np.ndarray


class SolveResult(NamedTuple):
    """Output of :func:`solve_recursive`.

    ``dq``: final Δq (n,), rad. ``dq_levels[k]``: Δq after level k. ``residuals[k]``:
    e_k − J_k Δq_final (for the identity level e_K − Δq_final, an n-vector) and
    ``residual_norms[k]`` their Euclidean norms (diagnostics: for extreme stacks they may
    overflow to inf while ``dq`` is finite). ``projectors[k]``: P_k (n×n; zero after an
    identity level), only with ``return_projectors=True``, else None.
    """

    dq: np.ndarray
    dq_levels: list[np.ndarray]
    residuals: list[np.ndarray]
    residual_norms: list[float]
    projectors: list[np.ndarray] | None = None


def _all_finite(x: np.ndarray) -> bool:
    """True if x holds no NaN/inf: the sum is finite, or else every entry is (call under
    ``np.errstate(over="ignore")``: a finite x may overflow in the sum)."""
    return math.isfinite(x.sum()) or bool(np.isfinite(x).all())


def _validate(
    levels: Sequence[StackLevel], n: int
) -> list[tuple[np.ndarray | None, np.ndarray, float]]:
    """Check a stack; return (J or None, e, max|J|) per level as float arrays."""
    if len(levels) == 0:
        raise SolverError("empty task stack: give at least one level")
    last = len(levels) - 1
    out: list[tuple[np.ndarray | None, np.ndarray, float]] = []
    for k, level in enumerate(levels):
        try:
            jac, err = level
        except (TypeError, ValueError) as exc:
            raise SolverError(
                f"level {k}: expected a (jacobian, error) pair, got {level!r}"
            ) from exc
        e = np.asarray(err, dtype=float)
        if jac is None:
            if k != last:
                raise SolverError(
                    f"level {k} is an identity (joint-space) level but {last - k} level(s) "
                    "follow it; it fills the remaining null space and must be last"
                )
            if e.shape != (n,):
                raise SolverError(
                    f"level {k} (identity): error has shape {e.shape}, expected ({n},)"
                )
            if not _all_finite(e):
                raise InvalidReference(f"level {k} (identity): error contains NaN or inf")
            out.append((None, e, 1.0))
            continue
        J = np.asarray(jac, dtype=float)
        if J.ndim != 2 or J.shape[1] != n:
            raise SolverError(
                f"level {k}: jacobian has shape {J.shape}, expected (m, {n}) for n = {n} joints"
            )
        if e.shape != (J.shape[0],):
            raise SolverError(
                f"level {k}: error has shape {e.shape} but jacobian has {J.shape[0]} rows "
                f"(shape {J.shape}); expected error shape ({J.shape[0]},)"
            )
        scale = float(np.abs(J).max()) if J.size else 0.0
        if not math.isfinite(scale):
            raise InvalidReference(f"level {k}: jacobian (shape {J.shape}) contains NaN or inf")
        if not _all_finite(e):
            raise InvalidReference(f"level {k}: error (shape {e.shape}) contains NaN or inf")
        out.append((J, e, scale))
    return out


def _check_n(n: int) -> int:
    """Return n as an int, or raise SolverError unless it is a positive integer."""
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n <= 0:
        raise SolverError(f"n (number of joints) must be a positive integer, got {n!r}")
    return int(n)


def _overflow(k: int, what: str) -> SolverError:
    """The error for a stack whose values are so extreme that the arithmetic overflowed."""
    return SolverError(f"level {k}: {what} is not finite (overflow: stack values too extreme)")


def solve_recursive(
    levels: Sequence[StackLevel],
    n: int,
    damping: float = DEFAULT_DAMPING,
    threshold: float = DEFAULT_THRESHOLD,
    rank_tol: float = DEFAULT_RANK_TOL,
    return_projectors: bool = False,
) -> SolveResult:
    """Reference solve of a task stack (highest priority first), explicit projectors.

    ``damping`` (λ_max), ``threshold`` (ε) and ``rank_tol`` are those of
    :func:`~wbc.solver.pseudoinverse.damped_pinv`. Each level steps with the damped
    pseudo-inverse of J̃_k and updates the projector with the exact one (same rank threshold),
    so that the projectors ``P_k`` are exact orthogonal projectors even where a level is damped
    (see the module docstring: a lower task cannot take over a direction a higher task only
    partly uses).
    """
    n = _check_n(n)
    check_damping_params(damping, threshold, rank_tol)
    P = np.eye(n)
    dq = np.zeros(n)
    dq_levels: list[np.ndarray] = []
    projectors: list[np.ndarray] = []
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):
        checked = _validate(levels, n)
        for k, (J, e, scale) in enumerate(checked):
            if J is None:
                dq = dq + P @ (e - dq)
                P = np.zeros((n, n))
            else:
                Jt = J @ P
                if not np.isfinite(Jt).all():
                    raise _overflow(k, "projected jacobian J_k P_{k-1}")
                tol = max(float(rank_tol), _PROJ_RTOL * scale)
                Jt_pinv = damped_pinv(Jt, damping, threshold, tol)  # the step: bounded
                Jt_pinv_exact = damped_pinv(Jt, 0.0, 0.0, tol)  # the projector: exact
                dq = dq + Jt_pinv @ (e - J @ dq)
                P = P - Jt_pinv_exact @ Jt
            if not np.isfinite(dq).all():
                raise _overflow(k, "dq")
            dq_levels.append(dq.copy())
            if return_projectors:
                projectors.append(P.copy())
        residuals = [e - (dq if J is None else J @ dq) for J, e, _ in checked]
    norms = [math.hypot(*r.tolist()) for r in residuals]
    return SolveResult(dq, dq_levels, residuals, norms, projectors if return_projectors else None)


class RecursiveSolver:
    """The same recursion as :func:`solve_recursive`, for the control tick.

    It keeps the projected Jacobians J̃_i and their exact pseudo-inverses (transposed) stacked
    in preallocated buffers, and never forms P: J_k P_{k-1} = J_k − (J_k [J̃_1^† …]) [J̃_1; …]
    and P_{K-1} v = v − [J̃_1^† …] ([J̃_1; …] v). The damped pseudo-inverse of J̃_k is only used
    for the step of level k (Δq += J̃_k⁺ (e_k − J_k Δq)) and is not kept: as in
    :func:`solve_recursive`, the projector is exact wherever a level is damped. Buffers grow if
    a stack has more than ``max_rows`` task rows in all. Not thread-safe (one solver per
    controller).

    ``jit``: use the compiled kernels (``wbc.kernels``: one call per level, the pseudo-inverse
    through a Jacobi eigen-decomposition of the m×m Gram matrix); False is the plain NumPy
    path, None the default (compiled when numba is available). Both give the same Δq to
    rounding, and the compiled path hands any stack with NaN, inf or extreme values to the
    NumPy path, so both raise the same errors.
    """

    def __init__(
        self,
        n: int,
        damping: float = DEFAULT_DAMPING,
        threshold: float = DEFAULT_THRESHOLD,
        rank_tol: float = DEFAULT_RANK_TOL,
        max_rows: int | None = None,
        *,
        jit: bool | None = None,
    ) -> None:
        self.n = _check_n(n)
        check_damping_params(damping, threshold, rank_tol)
        self.damping = float(damping)
        self.threshold = float(threshold)
        self.rank_tol = float(rank_tol)
        self.jit = kernels.resolve(jit)
        rows = self.n if max_rows is None else max(int(max_rows), 1)
        self._rows = 0
        self._work_size = 0
        self._state = np.empty(0)
        self._lock = np.empty(0)
        self._layout(rows, self._work_needed(rows, min(rows, 6)))

    def _work_needed(self, rows: int, m: int) -> int:
        """Scratch for a level of m rows: m (r + 2m + 2n) for A, G, U, W and the damped
        J̃⁺ᵀ, and 2n + r."""
        return max(m * (rows + 2 * m + 2 * self.n) + 1, 2 * self.n + rows)

    def _layout(self, rows: int, work: int) -> None:
        """One buffer for everything the compiled path writes: [Δq (n) | J̃ stack (rows × n) |
        J̃⁺ᵀ stack (rows × n) | scratch]; the filled rows are kept."""
        n = self.n
        old = self._state
        old_rows = self._rows
        state = np.empty(n + 2 * rows * n + work)
        self._state, self._rows, self._work_size = state, rows, work
        self._dq = state[:n]
        self._Jt = state[n : n + rows * n].reshape(rows, n)
        self._Jpt = state[n + rows * n : n + 2 * rows * n].reshape(rows, n)
        self._work = state[n + 2 * rows * n :]
        if old.size:
            self._dq[:] = old[:n]
            kept = min(old_rows, rows) * n
            self._Jt.flat[:kept] = old[n : n + kept]
            self._Jpt.flat[:kept] = old[n + old_rows * n : n + old_rows * n + kept]

    def _reserve(self, rows: int) -> None:
        """Make room for ``rows`` stacked task rows, keeping the rows already filled."""
        if rows <= self._rows:
            return
        size = max(rows, 2 * self._rows)
        self._layout(size, max(self._work_size, self._work_needed(size, 6)))

    def _reserve_work(self, m: int) -> None:
        """Scratch for a level of m rows (see ``_work_needed``)."""
        size = self._work_needed(self._rows, m)
        if self._work_size < size:
            self._layout(self._rows, size)

    def solve(self, levels: Sequence[StackLevel]) -> np.ndarray:
        """Δq (n,), rad, for a stack ordered highest priority first (a new array)."""
        if self.jit:
            dq = self._solve_jit(levels)
            if dq is not None:
                return dq
        return self._solve_numpy(levels)

    def _jit_stack(self, levels: Sequence[StackLevel]
                   ) -> tuple[list[np.ndarray], np.ndarray | None, int, int] | None:
        """(J, e, J, e, … of the task levels, the identity level's e or None, task rows,
        largest level) of a stack the compiled path takes as it is; None for the NumPy path
        (odd types or shapes)."""
        n = self.n
        count = len(levels)
        if count == 0:
            return None
        tasks = []
        identity = None
        rows = 0
        m_max = 0
        try:
            for k in range(count):
                J, e = levels[k]
                if type(e) is not np.ndarray or (e.dtype is not _F64 and e.dtype != _F64):
                    return None
                if J is None:
                    if k != count - 1 or e.shape != (n,):
                        return None
                    identity = e
                    continue
                if type(J) is not np.ndarray or (J.dtype is not _F64 and J.dtype != _F64):
                    return None
                shape = J.shape
                if len(shape) != 2 or shape[1] != n:
                    return None
                m = shape[0]
                if e.shape != (m,) or m == 0:
                    return None
                tasks.append(J)
                tasks.append(e)
                rows += m
                if m > m_max:
                    m_max = m
        except (TypeError, ValueError):  # not a (J, e) pair: the NumPy path says what is wrong
            return None
        return tasks, identity, rows, m_max

    def _buffers(self, rows: int, m_max: int) -> None:
        """Make room for ``rows`` stacked rows in all, the largest level having ``m_max``."""
        if rows > self._rows:
            self._reserve(rows)
        if m_max * (rows + 2 * m_max + 2 * self.n) >= self._work_size:
            self._reserve_work(m_max)

    def _range_buffers(self, rows: int, m_max: int) -> tuple[np.ndarray, int, np.ndarray]:
        """(state, its row capacity, lock scratch) for ``kernels.solve_in_range`` on task
        levels of ``rows`` rows in all (the largest ``m_max``): room is made for up to n held
        joints above them. Δq lands in ``state[:n]``."""
        n = self.n
        self._buffers(rows + n, max(m_max, n))
        lock = self._lock
        if lock.size < n * n + 2 * n:
            lock = self._lock = np.empty(n * n + 2 * n)
        return self._state, self._rows, lock

    def _solve_jit(self, levels: Sequence[StackLevel]) -> np.ndarray | None:
        """The compiled path; None when the stack needs the NumPy path (odd types, shapes,
        non-finite or extreme values), which then validates, rescales or raises.

        Stacks of one to four task levels (and the identity level) take one compiled call,
        longer ones one call per level."""
        stack = self._jit_stack(levels)
        if stack is None:
            return None
        tasks, identity, rows, m_max = stack
        self._buffers(rows, m_max)
        state, R = self._state, self._rows
        lam, eps, tol = self.damping, self.threshold, self.rank_tol
        has_identity = identity is not None
        if identity is None:
            identity = _NO_IDENTITY
        levels_count = len(tasks) // 2
        if levels_count == 2:  # the paper's stack first
            status = kernels.solve_2(*tasks, identity, has_identity, state, R, lam, eps, tol)
        elif levels_count == 1:
            status = kernels.solve_1(*tasks, identity, has_identity, state, R, lam, eps, tol)
        elif levels_count == 3:
            status = kernels.solve_3(*tasks, identity, has_identity, state, R, lam, eps, tol)
        elif levels_count == 4:
            status = kernels.solve_4(*tasks, identity, has_identity, state, R, lam, eps, tol)
        else:
            status = self._solve_levels(tasks, identity if has_identity else None)
        return None if status else self._dq.copy()

    def solve_in_range(self, levels: Sequence[StackLevel], q: np.ndarray, lower: np.ndarray,
                       upper: np.ndarray) -> tuple[np.ndarray, int] | None:
        """Δq of the stack with the joints that ``q + Δq`` would drive out of
        ``[lower, upper]`` held at their limit by a level above all tasks (the loop of
        ``WholeBodyController._solve_in_range``), and how many joints are held, in one compiled
        call. Δq is the solver's own buffer, overwritten by the next solve (copy what you
        keep). None when this does not apply (NumPy path, more than four task levels, odd
        input, a solve the kernels hand to NumPy): the caller then runs that loop itself.

        ``q``, ``lower``, ``upper``: float (n,) arrays, ``q`` finite (performance only: the
        same arithmetic as the loop, so the same Δq)."""
        if not self.jit:
            return None
        stack = self._jit_stack(levels)
        if stack is None:
            return None
        tasks, identity, rows, m_max = stack
        count = len(tasks) // 2
        if count > 4:
            return None
        state, capacity, lock = self._range_buffers(rows, m_max)
        has_identity = identity is not None
        if identity is None:
            identity = _NO_IDENTITY
        J1, e1 = (tasks[0], tasks[1]) if count else (_NO_TASK_J, _NO_TASK_E)
        J2, e2 = (tasks[2], tasks[3]) if count > 1 else (J1, e1)
        J3, e3 = (tasks[4], tasks[5]) if count > 2 else (J1, e1)
        J4, e4 = (tasks[6], tasks[7]) if count > 3 else (J1, e1)
        status, held = kernels.solve_in_range(
            count, J1, e1, J2, e2, J3, e3, J4, e4, identity, has_identity, state, capacity,
            self.damping, self.threshold, self.rank_tol, q, lower, upper, lock,
        )
        if status:
            return None
        return self._dq, held

    def _solve_levels(self, tasks: list[np.ndarray], identity: np.ndarray | None) -> int:
        """Any number of task levels, one compiled call each; the status of the kernels."""
        dq, Jt, Jpt, work = self._dq, self._Jt, self._Jpt, self._work
        lam, eps, tol = self.damping, self.threshold, self.rank_tol
        dq.fill(0.0)
        r = 0
        for k in range(0, len(tasks), 2):
            J, e = tasks[k], tasks[k + 1]
            if kernels.solve_level(J, e, r, Jt, Jpt, dq, lam, eps, tol, work):
                return 1
            r += J.shape[0]
        if identity is not None and kernels.solve_identity(identity, r, Jt, Jpt, dq, work):
            return 1
        return 0

    def _solve_numpy(self, levels: Sequence[StackLevel]) -> np.ndarray:
        """The plain NumPy path (also the fallback of the compiled one)."""
        dq = self._dq
        dq.fill(0.0)
        r = 0
        with np.errstate(over="ignore", invalid="ignore", under="ignore"):
            checked = _validate(levels, self.n)
            for k, (J, e, scale) in enumerate(checked):
                if J is None:
                    v = e - dq
                    if r:
                        v -= self._Jpt[:r].T @ (self._Jt[:r] @ v)
                    dq += v
                    continue
                m = J.shape[0]
                if m == 0:
                    continue
                self._reserve(r + m)
                Jt = self._Jt[r : r + m]
                if r:
                    np.subtract(J, (J @ self._Jpt[:r].T) @ self._Jt[:r], out=Jt)
                    jscale = float(np.abs(Jt).max())
                    if not math.isfinite(jscale):
                        raise _overflow(k, "projected jacobian J_k P_{k-1}")
                else:
                    Jt[...] = J
                    jscale = scale
                tol = max(self.rank_tol, _PROJ_RTOL * scale)
                Jpt, Jpt_exact = _pinv_pair_t(Jt, jscale, self.damping, self.threshold, tol)
                self._Jpt[r : r + m] = Jpt_exact  # the projector: exact
                dq += Jpt.T @ (e - J @ dq)  # the step: damped
                r += m
            if not _all_finite(dq):
                raise SolverError("dq is not finite (overflow: stack values too extreme)")
        return dq.copy()

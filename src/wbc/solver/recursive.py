"""Siciliano's recursive task-priority solver (method.md, "Solver").

For levels k = 1..K with Jacobian J_k (m_k×n) and error e_k (m_k,), P_0 = I, Δq_0 = 0:

    J̃_k  = J_k P_{k-1}
    Δq_k = Δq_{k-1} + J̃_k⁺ (e_k − J_k Δq_{k-1})
    P_k  = P_{k-1} − J̃_k⁺ J̃_k

and for a joint-space (identity) level, which fills the remaining null space and must be last:

    Δq_K = Δq_{K-1} + P_{K-1} (e_K − Δq_{K-1}).

Errors are position errors (m, rad), so Δq is a joint displacement (rad). ``⁺`` is
:func:`wbc.solver.pseudoinverse.damped_pinv`. :func:`solve_recursive` is the plain reference
with explicit n×n projectors; :class:`RecursiveSolver` is the same math for the 1 kHz tick,
with preallocated buffers and no n×n matrix at all.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from wbc.exceptions import InvalidReference, SolverError
from wbc.solver.pseudoinverse import (
    DEFAULT_DAMPING,
    DEFAULT_RANK_TOL,
    DEFAULT_THRESHOLD,
    _pinv_t,
    check_damping_params,
    damped_pinv,
)

__all__ = ["RecursiveSolver", "SolveResult", "StackLevel", "solve_recursive"]

_PROJ_RTOL = 1e-10
"""Singular values of J̃_k below this fraction of max|J_k| are projection round-off: zero."""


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
    :func:`~wbc.solver.pseudoinverse.damped_pinv`.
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
                Jt_pinv = damped_pinv(Jt, damping, threshold, tol)
                dq = dq + Jt_pinv @ (e - J @ dq)
                P = P - Jt_pinv @ Jt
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

    It keeps the projected Jacobians J̃_i and their pseudo-inverses (transposed) stacked in
    preallocated buffers, and never forms P: J_k P_{k-1} = J_k − (J_k [J̃_1⁺ …]) [J̃_1; …] and
    P_{K-1} v = v − [J̃_1⁺ …] ([J̃_1; …] v). Buffers grow if a stack has more than ``max_rows``
    task rows in all. Not thread-safe (one solver per controller).
    """

    def __init__(
        self,
        n: int,
        damping: float = DEFAULT_DAMPING,
        threshold: float = DEFAULT_THRESHOLD,
        rank_tol: float = DEFAULT_RANK_TOL,
        max_rows: int | None = None,
    ) -> None:
        self.n = _check_n(n)
        check_damping_params(damping, threshold, rank_tol)
        self.damping = float(damping)
        self.threshold = float(threshold)
        self.rank_tol = float(rank_tol)
        rows = self.n if max_rows is None else max(int(max_rows), 1)
        self._Jt = np.empty((rows, self.n))
        self._Jpt = np.empty((rows, self.n))
        self._dq = np.empty(self.n)

    def _reserve(self, rows: int) -> None:
        """Make room for ``rows`` stacked task rows, keeping the rows already filled."""
        if rows <= self._Jt.shape[0]:
            return
        size = max(rows, 2 * self._Jt.shape[0])
        for name in ("_Jt", "_Jpt"):
            old = getattr(self, name)
            new = np.empty((size, self.n))
            new[: old.shape[0]] = old
            setattr(self, name, new)

    def solve(self, levels: Sequence[StackLevel]) -> np.ndarray:
        """Δq (n,), rad, for a stack ordered highest priority first (a new array)."""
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
                Jpt = _pinv_t(Jt, jscale, self.damping, self.threshold, tol)
                self._Jpt[r : r + m] = Jpt
                dq += Jpt.T @ (e - J @ dq)
                r += m
            if not _all_finite(dq):
                raise SolverError("dq is not finite (overflow: stack values too extreme)")
        return dq.copy()

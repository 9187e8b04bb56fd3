"""The compiled solver's buffers for a caller that stacks its own levels.

`wbc.controller.fused` writes its tasks' rows straight into the solver's stacked rows and
calls ``compiled.solve_stack`` from inside its own kernel, instead of handing ``(J, e)`` pairs
to `RecursiveSolver.solve_in_range`; it takes the buffers that the solver would use, grown to
fit, from here.
"""

from __future__ import annotations

import numpy as np

from wbc.solver.recursive import RecursiveSolver

__all__ = ["stacked_buffers"]


def stacked_buffers(solver: RecursiveSolver, rows: int, levels: int) -> tuple:
    """``(J, e, offsets, state, state_rows, lock)`` of ``solver``'s compiled solve with the
    range lock, for ``rows`` task rows in ``levels`` task levels: the arrays
    ``compiled.solve_stack`` takes, grown like the solver grows them (valid until the solver
    grows them again: take them anew before each tick)."""
    n = solver.n
    if rows > solver._J.shape[0]:
        solver._J, solver._e = np.empty((rows, n)), np.empty(rows)
    if levels >= solver._offsets.shape[0]:
        solver._offsets = np.zeros(2 * levels + 1, dtype=np.int64)
    if rows + n > solver._rows or n > solver._m_max:  # the lock level has up to n rows
        solver._layout(max(rows + n, solver._rows), max(n, solver._m_max))
    return solver._J, solver._e, solver._offsets, solver._state, solver._rows, solver._lock

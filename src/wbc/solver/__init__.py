"""Task-priority solver: singularity-robust pseudo-inverse and Siciliano's recursion."""

from wbc.solver.pseudoinverse import (
    DEFAULT_DAMPING,
    DEFAULT_RANK_TOL,
    DEFAULT_THRESHOLD,
    damped_gain,
    damped_pinv,
    max_gain,
)
from wbc.solver.recursive import (
    RANGE_TOL,
    RecursiveSolver,
    SolveResult,
    StackLevel,
    solve_in_range,
    solve_recursive,
)

__all__ = [
    "DEFAULT_DAMPING",
    "DEFAULT_RANK_TOL",
    "DEFAULT_THRESHOLD",
    "RANGE_TOL",
    "RecursiveSolver",
    "SolveResult",
    "StackLevel",
    "damped_gain",
    "damped_pinv",
    "max_gain",
    "solve_in_range",
    "solve_recursive",
]

"""Shadowed tasks: a task whose Jacobian the higher levels' null space projects to ≈ 0.

In Siciliano's recursion a task acts only through ``J P``, ``P`` the projector onto the null
space of every higher task's Jacobian. ``J P ≈ 0`` means the task cannot act at all; the
higher tasks at which the rank of ``J P`` drops (walking down the stack) are what shadows it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: a singular value of J P below this fraction of J's largest counts as zero
SHADOW_TOLERANCE = 1e-6


def _rank(J: np.ndarray, scale: float) -> int:
    if J.size == 0:
        return 0
    return int(np.count_nonzero(np.linalg.svd(J, compute_uv=False) > SHADOW_TOLERANCE * scale))


def shadowing(J: np.ndarray | None, higher: Sequence[tuple[str, np.ndarray | None]],
              n: int) -> tuple[bool, tuple[str, ...]]:
    """Whether a task of Jacobian ``J`` (None: identity, n × n) is fully shadowed by the
    ``higher`` levels (name, Jacobian), and the names of those that take its rank."""
    J = np.eye(n) if J is None else np.asarray(J, dtype=float)
    scale = float(np.linalg.norm(J, 2)) if J.size else 0.0
    if scale == 0.0:
        return True, ()
    P = np.eye(n)
    rank = _rank(J, scale)
    takers: list[str] = []
    for name, Ji in higher:
        JP = P if Ji is None else np.asarray(Ji, dtype=float) @ P
        P = P - np.linalg.pinv(JP, rcond=1e-9) @ JP
        r = _rank(J @ P, scale)
        if r < rank:
            takers.append(name)
            rank = r
        if rank == 0:
            break
    return rank == 0, tuple(takers)

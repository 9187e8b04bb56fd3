"""Compiled (numba) kernels of the tasks: a pose task's error and solver input.

The NumPy reference is each task's ``compute`` on the NumPy path (``Kinematics(jit=False)``).
"""

from __future__ import annotations

import numpy as np

from wbc.kernels import njit as _njit
from wbc.model.compiled import orientation_error

__all__ = ["pose_task"]


@_njit
def pose_task(R, p, Rd, pd, gain, velocity, dt, rows0, rows1, error, e):
    """A pose task's error and solver input.

    ``full = [p_d − p; R log(Rᵀ R_d)]``, ``error = full[rows0:rows1]`` and
    ``e = gain · error + velocity · dt``.
    """
    full = np.empty(6)
    for i in range(3):
        full[i] = pd[i] - p[i]
    if rows1 > 3:
        orientation_error(R, Rd, full[3:])
    for i in range(rows1 - rows0):
        error[i] = full[rows0 + i]
        e[i] = gain[i] * error[i]
        e[i] += velocity[i] * dt

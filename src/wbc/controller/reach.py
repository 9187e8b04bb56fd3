"""Reaching with the hands while balancing (issue 14): the stance frame, a minimum-jerk path
for a hand task, and the whole-body reach stack (`enable_reach`).

Whole-body reach (``whole_body=True``): the CoM task keeps only its ground projection
(``ComTask.axes = "xy"``, with the ZMP regulator) at its priority, the hand tasks go just
below it, then the CoM height (`ComHeightTask`), the pelvis orientation and the postures:

    feet ≻ CoM x, y (+ZMP) ≻ hands ≻ CoM height ≻ pelvis ≻ trunk ≻ arms ≻ joint limits

A hand target the arm reaches alone is reached with the lower tasks met too (they act in the
hand's null space, which still holds the arm's redundancy and the legs, so the trunk, pelvis
and CoM height come back to their targets); one it cannot reach takes the trunk (waist),
the pelvis orientation (bending at the hips) and the CoM height (squatting) from those lower
tasks, never the feet or the CoM's ground projection. A target out of reach leaves the hand
task in error (the solver's damping keeps the step bounded) and the higher tasks untouched.

Arm-only reach (``whole_body=False``): the hand tasks where `WholeBodyController.add_task`
puts them (above the arms' posture only): feet ≻ CoM (3-D) ≻ pelvis ≻ trunk ≻ hands ≻ arms.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from wbc.controller.controller import WholeBodyController
from wbc.exceptions import InvalidReference, TaskDefinitionError
from wbc.model.kinematics import Kinematics
from wbc.model.so3 import exp3, log3
from wbc.tasks import ComHeightTask, ComTask, Task

__all__ = ["HAND_WEIGHT", "HEIGHT_GAIN", "HEIGHT_MAX_STEP", "POSTURE_WEIGHT", "REACH_WEIGHT",
           "MinimumJerk", "enable_reach", "stance_frame"]

HEIGHT_GAIN = 0.2
"""Per-tick gain of the height task of a reach (through the servos, k/d = 25 /s: 5 /s)."""
HEIGHT_FRAME: str | None = "pelvis"
"""The height that yields to the hands: the pelvis frame's (None: the CoM's). The CoM height
would make the legs stretch when an arm goes down (the arm's mass lowers the CoM, the height
task lifts the body back) until the knees are straight, a singularity; the pelvis height
does not depend on the arms."""
POSTURE_MAX_STEP: float | None = None
"""[rad] per-tick bound on the steps of the pelvis, trunk and arms posture tasks during a
reach (`Task.max_step`; None: none). In the kinematic loop (``q ← q_ref``) a bound stops the
runaway of a large posture error through a weakly projected direction; on the simulated
robot (servos, sag) a bound of 0.01 rad let the pelvis pitch away under a payload (the
correction is capped while the sag is not), so none by default."""
REACH_WEIGHT = 0.25
"""`Task.weight` of the height task during a reach: the default stack's solver damping
(λ = 0.005, ε = 0.01, chosen for the CoM height at the stance) acts on it as λ = 0.02,
ε = 0.04 (the solver's generic values)."""
HAND_WEIGHT = 0.05
"""`Task.weight` of the hand tasks: the damping acts on them as λ = 0.1 m/rad, ε = 0.2 m/rad,
so a hand direction with σ ≥ 0.2 m/rad (the arm and trunk away from a singularity) is exact
and the largest gain is 5.8 rad/m (`POSTURE_WEIGHT` has the formula). At 0.25 (gain 29
rad/m) a hand lagging its path by 2 cm (the step bound) asked 0.5 rad of the arm in a tick
near a straight elbow: the command's speed limit scaled the whole step down to a few per cent
for tens of ticks and the feet's correction with it (feet error 3–6 mm on deep or crossing
reaches of the map; 0.7–1.2 mm at 0.05)."""
POSTURE_WEIGHT = 0.01
"""`Task.weight` of the pelvis, trunk and arms posture tasks during a reach. Below the hands
these levels see the higher levels' motion of their joints as error (``e_k − J_k Δq``) and
can only correct it through what the hands leave free, a direction that is weak
(σ of ``J_k P`` → 0) as soon as the trunk or legs help the hand. A damped inverse turns such
a residual into a step up to ``c / (2 λ)`` times its size: 25 at ``c`` = 0.25, which flung the
other arm 3 rad per tick (measured on the reach to (0.25, 0.1, 0.25)) and made the command's
speed limit scale the whole step down. At ``c`` = 0.01 the largest gain is 1.15
(``c / (2 λ √(1 − r²))``, r = λ/ε; `wbc.solver.pseudoinverse`), like a gradient projected into
the null space (Liégeois): a posture level never steps a joint much more than its own
residual, still corrects all of it in a direction no higher task uses (σ = 1 is at ε/c: exact),
and yields smoothly where one does (docs/manipulation.md)."""
HEIGHT_MAX_STEP = 1e-3
"""[m] per-tick bound on the height task's step (through the servos ≈ 25 mm/s)."""


def stance_frame(kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
    """The stance frame ``(R, p)`` in the reference sole frame: origin midway between the sole
    centres, on the floor (the soles' mean height), x forward (the mean of the soles' x axes,
    level), z up (the reference sole's normal)."""
    R_l, p_l = kin.sole_pose("left")
    R_r, p_r = kin.sole_pose("right")
    x = R_l[:, 0] + R_r[:, 0]
    x[2] = 0.0
    x /= np.linalg.norm(x)
    z = np.array([0.0, 0.0, 1.0])
    R = np.column_stack([x, np.cross(z, x), z])
    return R, 0.5 * (p_l + p_r)


def _min_jerk(s: float) -> tuple[float, float]:
    """The minimum-jerk profile ``10 s³ − 15 s⁴ + 6 s⁵`` and its derivative at ``s`` ∈ [0, 1]."""
    if s <= 0.0:
        return 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0
    return s**3 * (10.0 + s * (-15.0 + 6.0 * s)), 30.0 * s * s * (1.0 - s) ** 2


class MinimumJerk:
    """A `wbc.tasks.frame.FrameReference` from the current pose to a target over ``duration``
    [s] from ``t0`` [s], minimum jerk (zero velocity and acceleration at both ends), then held.

    ``p0``, ``p1`` (3,) [m]: start and target positions; ``R0``, ``R1`` (3, 3): start and target
    rotations (None: position only); ``dim``: the task's dimension (3: position, 6: pose,
    velocity ``[v, ω]``; 3 with rotations: orientation only). Everything in the reference sole
    frame.
    """

    def __init__(self, p0: np.ndarray, p1: np.ndarray, t0: float, duration: float, *,
                 R0: np.ndarray | None = None, R1: np.ndarray | None = None, dim: int = 3):
        if not (math.isfinite(duration) and duration > 0):
            raise InvalidReference(f"minimum-jerk duration must be > 0 [s], got {duration!r}")
        self.p0, self.p1 = np.array(p0, dtype=float), np.array(p1, dtype=float)
        self.t0, self.duration = float(t0), float(duration)
        self.R0 = None if R0 is None else np.array(R0, dtype=float)
        self.w = None if R0 is None or R1 is None else self.R0 @ log3(self.R0.T @ R1)
        self.dim = dim
        self._v = np.zeros(dim)

    def __call__(self, t: float) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray]:
        s, ds = _min_jerk((t - self.t0) / self.duration)
        ds /= self.duration
        v = self._v
        position = None
        if self.dim == 6 or self.w is None:
            position = self.p0 + s * (self.p1 - self.p0)
            v[:3] = ds * (self.p1 - self.p0)
        rotation = None
        if self.w is not None:
            rotation = exp3(s * self.w) @ self.R0
            v[-3:] = ds * self.w
        return position, rotation, v


def enable_reach(ctrl: WholeBodyController, hands: Sequence[Task], *, whole_body: bool = True,
                 blend_time: float | None = None, height_gain: float = HEIGHT_GAIN,
                 height_max_step: float | None = HEIGHT_MAX_STEP,
                 height_frame: str | None = HEIGHT_FRAME,
                 posture_max_step: float | None = POSTURE_MAX_STEP,
                 weight: float = REACH_WEIGHT, hand_weight: float = HAND_WEIGHT,
                 posture_weight: float = POSTURE_WEIGHT) -> ComHeightTask | None:
    """Add the hand tasks ``hands`` to the default stack ``ctrl`` for a reach.

    ``whole_body``: the whole-body reach of this module's docstring (the CoM task set to
    ``axes="xy"``, a `ComHeightTask` ``com_height`` added below the hands, which it returns);
    False: the arm-only reach (each hand where `add_task` puts it; returns None). The stack
    must hold the tasks ``feet`` and ``com`` (`default_stack`); TaskDefinitionError otherwise.
    """
    for task in ctrl.tasks:  # bounded gain and steps below the hands (POSTURE_*)
        if task.name in ("pelvis", "trunk", "arms"):
            if task.max_step is None:
                task.max_step = posture_max_step
            task.weight = posture_weight
    for hand in hands:
        hand.weight = hand_weight
    com = ctrl.task("com")
    if not isinstance(com, ComTask):
        raise TaskDefinitionError(f"task 'com' must be a ComTask for a reach, got {type(com).__name__}")
    if not hands:
        raise TaskDefinitionError("a reach needs at least one hand task")
    if not whole_body:
        for hand in hands:
            ctrl.add_task(hand, blend_time=blend_time)
        return None
    height = ComHeightTask(gain=height_gain, max_step=height_max_step, frame=height_frame,
                           name="height")
    height.weight = weight
    tasks = list(ctrl.tasks)
    i = tasks.index(com) + 1
    new = tasks[:i] + list(hands) + [height] + tasks[i:]
    com.axes = "xy"
    if height_frame is None and com.desired is not None:  # the 3-D task's target height
        height.set_target(float(com.desired[2]))
    ctrl.set_stack(new, blend_time)
    return height

"""The paper's three-task controller, ready to use."""

from __future__ import annotations

from wbc.controller.controller import WholeBodyController
from wbc.controller.sag import SagCompensation
from wbc.controller.zmp_regulation import make_regulator
from wbc.model.robot import RobotModel
from wbc.solver.pseudoinverse import DEFAULT_DAMPING, DEFAULT_THRESHOLD
from wbc.solver.recursive import RecursiveSolver
from wbc.tasks import ComTask, FrameTask, JointLimitTask, PostureTask, RelativeFootPoseTask

#: substrings naming the leg joints; every other controlled joint is "upper body"
LEG_JOINT_KEYS = ("hip", "knee", "ankle")

#: singularity-robust pseudo-inverse of the default stack (see ``paper_stack``)
SOLVER_DAMPING = 0.005
SOLVER_THRESHOLD = 0.01


def upper_body_joints(robot: RobotModel) -> tuple[str, ...]:
    """The controlled joints that are not leg joints (waist, neck, arms, grippers)."""
    return tuple(j for j in robot.joint_names if not any(k in j for k in LEG_JOINT_KEYS))


def paper_stack(
    robot: RobotModel,
    *,
    zmp: str = "damping",
    dt: float = 0.001,
    reference_foot: str = "left",
    feet_gain: float = 1.0,
    com_gain: float = 1.0,
    beta: float = 1e-3,
    zmp_gains: dict[str, float] | None = None,
    sag_compensation: bool | str = "model",
    posture: bool = True,
    posture_gain: float = 1.0,
    pelvis_frame: str | None = "pelvis",
    pelvis_gain: float = 1.0,
    com_lead: float = 0.04,
    align_to_support: float | None = 0.5,
    solver_damping: float = SOLVER_DAMPING,
    solver_threshold: float = SOLVER_THRESHOLD,
    literal: bool = False,
) -> WholeBodyController:
    """Feet relative pose ≻ CoM with ZMP regulation (``zmp`` mode) ≻ [upper-body posture ≻
    pelvis orientation] ≻ joint-limit avoidance.

    The bracketed tasks are the paper's "tasks between 2 and 3" (``posture=False`` leaves the
    paper's bare three). Why they are there (docs/experiments.md): with ``q_ref = q + Δq`` a
    direction no task constrains has no servo stiffness at all, and the minimum-norm CoM
    solution leans on the heavy trunk and the arms, so a squat drifts from cycle to cycle and
    drives the ankles to their stops. ``posture`` holds the upper-body joints (waist, neck,
    arms: ``upper_body_joints``) at their posture at ``reset`` with ``posture_gain``, and
    ``pelvis_frame`` (None: no such task) holds that frame's orientation with ``pelvis_gain``;
    the CoM then moves with the legs only and every joint is determined by the stack, so the
    joint-limit task
    has no null space left on HOAP-3 (it acts again as soon as a task is removed).

    ``sag_compensation``: ``"model"`` (default) adds the static servo sag to ``q_ref`` with
    the weight distributed from the kinematics, ``"measured"`` with the sole sensors' normal
    forces, False/None not at all (``wbc.controller.sag``; needs the robot's
    ``servo_stiffness``). ``com_lead`` [s]: the CoM reference velocity is fed forward over
    ``dt + com_lead`` (the servo lag ``d/k``). ``align_to_support`` [s]: the CoM target's
    x, y moves onto the support centre over that time (None: stays where captured).
    ``solver_damping``/``solver_threshold``: the pseudo-inverse's λ_max and ε [m/rad]: the
    CoM height direction at the nearly straight-kneed stance has σ ≈ 0.01-0.02 m/rad, which
    the solver's generic defaults (0.02/0.04) damp to a fifth of its exact step.

    ``literal=True`` is the paper's stack as written: its three tasks only, no sag
    compensation, a one-tick feedforward, the CoM target where captured and the solver's
    generic damping (the other keywords of this paragraph are then ignored).
    """
    if literal:
        posture, sag_compensation, com_lead, align_to_support = False, False, 0.0, None
        solver_damping, solver_threshold = DEFAULT_DAMPING, DEFAULT_THRESHOLD
    regulator = make_regulator(zmp, dt=dt, **(zmp_gains or {}))
    tasks = [
        RelativeFootPoseTask(gain=feet_gain),
        ComTask(gain=com_gain, regulator=regulator, lead=com_lead,
                align_to_support=align_to_support),
    ]
    if posture:
        tasks.append(PostureTask(robot, upper_body_joints(robot), gain=posture_gain,
                                 name="upper_body"))
    if posture and pelvis_frame is not None:
        tasks.append(FrameTask(pelvis_frame, "orientation", gain=pelvis_gain, name="pelvis"))
    tasks.append(JointLimitTask(robot, beta=beta))
    sag = None
    if sag_compensation and robot.servo_stiffness is not None:
        forces = "model" if sag_compensation is True else str(sag_compensation)
        sag = SagCompensation(robot, robot.servo_stiffness, forces=forces)
    solver = RecursiveSolver(robot.n, damping=solver_damping, threshold=solver_threshold)
    return WholeBodyController(
        robot, tasks, dt=dt, reference_foot=reference_foot, sag_compensation=sag, solver=solver
    )

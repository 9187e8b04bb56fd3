"""What the manipulation scenarios share (issue 14: ``reach``, ``carry``, ``hand-push``): the
hand tasks and their path (`setup_hands`), the log columns, the ZMP's margin to the support
polygon, the metrics and the figure.

Targets are in the *stance frame* (`wbc.controller.reach.stance_frame`: origin midway between
the sole centres on the floor, x forward, z up), fixed when the controller starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wbc.controller.reach import MinimumJerk, enable_reach, stance_frame
from wbc.model.so3 import rpy_matrix
from wbc.scenarios.kind import ScenarioKind
from wbc.tasks import FrameTask

HANDS = ("left", "right", "both")
STACKS = ("whole-body", "arm-only")
HAND_GAIN = 1.0
"""Per-tick gain of a hand task (as the feet's and the CoM's)."""
HAND_LEAD = 0.04
"""[s] the path's velocity fed forward over dt + this (the servo lag d/k, as the CoM's)."""
HAND_MAX_STEP = 0.02
"""[m] per-tick bound on a hand task's step (`Task.max_step`): with ``q_ref = q + Δq`` the
servos (k/d = 25 /s) turn a step into a velocity, so 0.02 m is ≈ 0.5 m/s of hand speed."""
POSTURE_MAX_STEP = 0.01
"""[rad] `Task.max_step` of the pelvis and posture tasks in a whole-body reach (none in an
arm-only one: measured, docs/manipulation.md)."""
APPROACH_START = 0.5
"""[s] the hands start moving this long after the controller's start (its start blend)."""

LOG_COLUMNS = ("hand_err", "hand_x", "hand_y", "hand_z", "com_xy_err", "zmp_x", "zmp_y",
               "zmp_margin", "hand_force_x", "hand_force_y", "payload_kg")


STALL_LOSS = 0.01
"""[m] a hand this much farther from its goal than it has been closest, and this far from its
path's point, is losing ground."""
STALL_WINDOW = 0.3
"""[s] after its path, a hand whose distance to the goal shrank by less than `STALL_GAIN` over
this long has stalled."""
STALL_GAIN = 0.001
HOLD_STOP = 0.1
"""[s] a hand that holds stops over this long: its reference decelerates from the path's
point and velocity at the hold with a smoothstep velocity profile (stopping ``v T / 2``
farther on). Held at once instead (the path's velocity feed-forward and its lead dropped in
one tick), a reach out of reach at 0.47 m/s asked a 0.13 rad step of the arm: the command's
speed limit scaled the whole step to 4 % for some ticks, the feet's correction with it (feet
error 2.3 mm)."""
EFFORT_LIMIT = 0.6
"""A hand holds where it is when the static torque of a joint (the sag model's,
`SagCompensation.torque`) passes this fraction of its effort limit: a deeper bend or squat
would exceed what the servos can hold (HOAP-3's hip pitch: 3 N m)."""


class ClosestApproach:
    """A hand's reference: its ``path`` (a `MinimumJerk`) until the hand stalls, then held
    where the hand is. Stalled: farther from ``goal`` than its closest by `STALL_LOSS`
    (a target out of reach, the body folding after it), after the path's end less than
    `STALL_GAIN` closer over `STALL_WINDOW`, or a joint's static torque past `EFFORT_LIMIT`
    of its limit (``effort``: a callable giving the largest ratio; None: not checked). A
    target out of reach is so approached as close as the stack allows and held there instead
    of being pulled at forever."""

    def __init__(self, path: MinimumJerk, task: FrameTask, kin: Any, goal: np.ndarray,
                 effort: Any = None):
        self.path, self.task, self.kin, self.effort = path, task, kin, effort
        self.goal = np.array(goal, dtype=float)
        self.best = math.inf
        self.history: list[tuple[float, float]] = []
        self.held: np.ndarray | None = None
        self.held_at: float | None = None
        self.reason: str | None = None  # why it holds
        self._zero = np.zeros(task.dim)
        self._v0 = np.zeros(3)

    def __call__(self, t: float) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray]:
        if self.held is not None:
            return self._stop(t)
        p = self.kin.frame_pose(self.task.frame)[1]
        d = float(np.linalg.norm(self.goal - p))
        self.best = min(self.best, d)
        end = self.path.t0 + self.path.duration
        self.history.append((t, d))
        while self.history and self.history[0][0] < t - STALL_WINDOW:
            self.history.pop(0)
        reason = None
        if d > self.best + STALL_LOSS and float(np.linalg.norm(self.task.error[:3])) > STALL_LOSS:
            reason = "losing ground"  # and not following its path
        elif t > end + STALL_WINDOW and d > 0.005 and self.history[0][1] - d < STALL_GAIN:
            reason = "stalled"
        elif self.effort is not None and self.effort() > EFFORT_LIMIT:
            reason = "effort"
        position, rotation, velocity = self.path(t)
        if reason is None:
            return position, rotation, velocity
        self.held_at, self.reason = t, reason
        self.held = p.copy()
        self._v0 = velocity[:3].copy() if position is not None else np.zeros(3)
        return self._stop(t)

    def _stop(self, t: float) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray]:
        """The reference while held: from the path's point and velocity at the hold to rest
        over `HOLD_STOP` (velocity ``v₀ (1 − 3s² + 2s³)``, its integral the position)."""
        s = min(max((t - self.held_at) / HOLD_STOP, 0.0), 1.0)
        v = self._zero
        v[:3] = self._v0 * (1.0 - s * s * (3.0 - 2.0 * s))
        return self.held + self._v0 * HOLD_STOP * (s - s**3 + 0.5 * s**4), None, v


@dataclass
class Hands:
    """The hand tasks of a run and what the metrics need."""

    tasks: list[FrameTask]
    R: np.ndarray  # the stance frame in the reference sole frame
    p: np.ndarray
    approach_end: float  # [s] controller time
    corners: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    torso_z0: float | None = None  # [m] the torso frame's height at the start (kinematics)


def frames(hand: str) -> tuple[str, ...]:
    """The hand-tip frames of ``left``, ``right`` or ``both``."""
    return {"left": ("l_hand_tip",), "right": ("r_hand_tip",),
            "both": ("l_hand_tip", "r_hand_tip")}[hand]


def setup_hands(loop: Any, hand: str, target: tuple[float, ...] | None = None,
                orientation: tuple[float, ...] | None = None, approach: float = 1.5,
                whole_body: bool = True, closest: bool = True) -> Hands:
    """Hand tasks for ``hand`` added to the loop's stack (`enable_reach`), moving from where
    they are to ``target`` (stance frame [m]; both hands: their midpoint, the spacing kept;
    None: stay) with ``orientation`` (roll, pitch, yaw [rad] in the stance frame, None: keep
    the current one) along a minimum-jerk path of ``approach`` [s] from `APPROACH_START`;
    ``closest``: held where they stall (`ClosestApproach`), else the path only (a hand pushed
    or loaded away from its target must come back to it)."""
    ctrl = loop.ctrl
    # no joint-limit fade (docs/limits.md) while reaching: its 0.15 rad band slows an arm that
    # must go near a limit (a nearly straight elbow) and the reach of (0.25, 0.1, 0.25) then
    # stopped 15 mm short and rocked; a target out of reach is held by `ClosestApproach`
    ctrl.solver.limit_margin = 0.0
    kin = ctrl.kin
    R, p = stance_frame(kin)
    effort = None
    if ctrl.sag_compensation is not None:
        limit = np.where(loop.robot.effort_limit > 0, loop.robot.effort_limit, np.inf)

        def effort() -> float:
            return float(np.max(np.abs(ctrl.sag_compensation.torque) / limit))
    mode = "position" if orientation is None else "pose"
    tasks = [FrameTask(f, mode, gain=HAND_GAIN, max_step=HAND_MAX_STEP,
                       lead=HAND_LEAD) for f in frames(hand)]
    starts = [kin.frame_pose(t.frame) for t in tasks]
    mid = np.mean([s[1] for s in starts], axis=0)
    goal = mid if target is None else p + R @ np.asarray(target, dtype=float)
    R_goal = None if orientation is None else R @ rpy_matrix(*orientation)
    for task, (R0, p0) in zip(tasks, starts, strict=True):
        task.set_target(p0, R0)
        path = MinimumJerk(p0, goal + (p0 - mid), APPROACH_START, approach,
                           R0=None if R_goal is None else R0, R1=R_goal, dim=task.dim)
        task.reference = (ClosestApproach(path, task, kin, goal + (p0 - mid), effort)
                          if closest else path)
    enable_reach(ctrl, tasks, whole_body=whole_body, blend_time=0.2,
                 posture_max_step=POSTURE_MAX_STEP if whole_body else None)
    if loop.supervisor is not None:  # the trunk may bend: a fall is a tilt beyond the posture's
        loop.supervisor.fall.relative_tilt = True
    hands = Hands(tasks, R, p, APPROACH_START + approach)
    hands.corners = _support_corners(loop.robot, kin)
    torso = loop.robot.torso_frame
    hands.torso_z0 = float(kin.frame_pose(torso)[1][2]) if torso else None
    loop.hands = hands
    return hands


def fell(loop: Any) -> bool:
    """A fall, for a robot that may bend and squat on purpose: the torso's tilt beyond the
    tilt its measured posture gives it on flat soles by more than `FALL_TILT`, or its height
    below `FALL_HEIGHT_RATIO` of the height the posture gives it (both scaled from the start);
    a robot that tips over, lifts or slides a foot departs from its kinematics."""
    from wbc.sim.mujoco_backend import FALL_HEIGHT_RATIO, FALL_TILT

    sim, hands = loop.sim, loop.hands
    torso = loop.robot.torso_frame
    if torso is None or hands.torso_z0 is None:
        return sim.fell()
    R, p = loop.ctrl.kin.frame_pose(torso)
    tilt = math.acos(max(-1.0, min(1.0, float(R[2, 2]))))
    low = sim.torso_height() < FALL_HEIGHT_RATIO * sim.initial_torso_height * p[2] / hands.torso_z0
    return low or sim.torso_tilt() - tilt > FALL_TILT


def _support_corners(robot: Any, kin: Any) -> np.ndarray:
    """The corners (8, 2) of both sole rectangles in the reference sole frame."""
    length, width = robot.sole_size
    box = np.array([[sx * length / 2, sy * width / 2, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
    out = []
    for side in ("left", "right"):
        Rs, ps = kin.sole_pose(side)
        out += [(ps + Rs @ c)[:2] for c in box]
    return np.array(out)


def _cross(o: tuple, a: tuple, b: tuple) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise) of 2-D points (monotone chain)."""
    pts = sorted(map(tuple, points))

    def half(seq: list) -> list:
        out: list = []
        for q in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], q) <= 0:
                out.pop()
            out.append(q)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def polygon_margin(point: np.ndarray, corners: np.ndarray) -> float:
    """Signed distance [m] of ``point`` (2,) to the edge of the convex hull of ``corners``
    (positive inside)."""
    hull = _hull(corners)
    margin = math.inf
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        edge = b - a
        normal = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)  # inward (CCW)
        margin = min(margin, float((point - a) @ normal))
    return margin


def zmp_point(kin: Any, zmp: Any) -> np.ndarray | None:
    """The ZMP of both feet (2,) [m] in the reference sole frame (None without a load)."""
    if zmp is None or (not zmp.left_valid and not zmp.right_valid):
        return None
    total, out = 0.0, np.zeros(2)
    for side, ok, w, z in (("left", zmp.left_valid, zmp.w_left, zmp.zmp_left),
                           ("right", zmp.right_valid, zmp.w_right, zmp.zmp_right)):
        if ok:
            Rs, ps = kin.sole_pose(side)
            out += w * (ps + Rs @ np.array([z[0], z[1], 0.0]))[:2]
            total += w
    return out / total


def _goal_error(task: FrameTask, kin: Any) -> float:
    """Distance [m] of the hand to its goal (its reference's, else its target)."""
    goal = getattr(task.reference, "goal", None)
    if goal is None:
        return float(np.linalg.norm(task.error[:3]))
    return float(np.linalg.norm(goal - kin.frame_pose(task.frame)[1]))


def log_row(loop: Any, row: Any, index: dict[str, int]) -> None:
    """The `LOG_COLUMNS` of one row."""
    hands: Hands = loop.hands
    kin = loop.ctrl.kin
    row[index["hand_err"]] = max(_goal_error(t, kin) for t in hands.tasks)
    mid = np.mean([kin.frame_pose(t.frame)[1] for t in hands.tasks], axis=0)
    i = index["hand_x"]
    row[i:i + 3] = hands.R.T @ (mid - hands.p)
    row[index["com_xy_err"]] = float(np.linalg.norm(loop.ctrl.task("com").error[:2]))
    z = zmp_point(kin, loop.ctrl.info.zmp)
    if z is not None:
        row[index["zmp_x"]:index["zmp_x"] + 2] = (hands.R.T @ np.append(z - hands.p[:2], 0.0))[:2]
        row[index["zmp_margin"]] = polygon_margin(z, hands.corners)
    else:
        row[index["zmp_x"]:index["zmp_x"] + 2] = np.nan
        row[index["zmp_margin"]] = np.nan
    applied = getattr(loop.bot, "applied", None)
    row[index["hand_force_x"]:index["hand_force_x"] + 2] = (0.0, 0.0) if applied is None else applied[:2]
    payload = getattr(loop.bot, "payload", None)
    row[index["payload_kg"]] = payload.mass if payload is not None and loop.bot.attached else 0.0


def metrics(sc: Any, log: Any, approach_end: float) -> dict[str, Any]:
    """``hand_err_final_m``, ``hand_err_max_m`` (after ``approach_end`` [s]), the CoM's
    ground projection error (max over the run), the ZMP's smallest margin to the support
    polygon."""
    t = log.col("time")
    err = log.col("hand_err")
    after = t >= approach_end
    margin = log.col("zmp_margin")
    com = log.col("com_xy_err")

    def top(x: np.ndarray) -> float | None:
        x = x[np.isfinite(x)]
        return float(np.max(x)) if x.size else None

    finite = margin[np.isfinite(margin)]
    return {
        "hand_err_final_m": float(err[-1]) if err.size else None,
        "hand_err_max_m": top(err[after]),
        "com_xy_err_max_m": top(com),
        "zmp_margin_min_m": float(np.min(finite)) if finite.size else None,
        "approach_end_s": approach_end,
    }


def figure(log: dict[str, Any], out: Path, name: str) -> list[str]:
    """``NAME.png``: hand error, the CoM's ground projection error, the ZMP (stance frame)
    and its margin to the support polygon."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = log["time"]
    fig, ax = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    ax[0].plot(t, 1000 * log["hand_err"])
    ax[0].set_ylabel("hand error [mm]")
    ax[1].plot(t, 1000 * log["com_xy_err"])
    ax[1].set_ylabel("CoM x,y error [mm]")
    ax[2].plot(t, 1000 * log["zmp_x"], label="x")
    ax[2].plot(t, 1000 * log["zmp_y"], label="y")
    ax[2].set_ylabel("ZMP, stance frame [mm]")
    ax[2].legend(fontsize=8)
    ax[3].plot(t, 1000 * log["zmp_margin"])
    ax[3].axhline(15.0, color="k", ls=":", lw=0.8)
    ax[3].set_ylabel("ZMP margin [mm]")
    ax[3].set_xlabel("time [s]")
    fig.suptitle(name)
    fig.tight_layout()
    fig.savefig(out / f"{name}.png", dpi=90)
    plt.close(fig)
    return [f"{name}.png"]


class ManipulationKind(ScenarioKind):
    """What the manipulation scenarios share: their log columns and rows (`log_row`) and
    their fall test (`fell`: the torso tilt beyond what the posture explains)."""

    log_columns = LOG_COLUMNS

    def log_row(self, loop: Any, row: Any, index: dict[str, int]) -> None:
        log_row(loop, row, index)

    def fell(self, loop: Any) -> bool:
        return fell(loop)

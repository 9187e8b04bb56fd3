"""Walking: a footstep plan (`wbc.walking`) tracked by the same continuous stack.

Nothing in the control law switches: every tick the walk feeds the paper's task 1 (the pose
of the swing foot relative to the stance foot) and task 2 (the CoM of the preview-control
plan) their references, expressed in the stance sole's frame; at each step the reference foot
of the stack becomes the new stance foot (`WholeBodyController.set_reference_foot`, in double
support once it carries half the weight), every reference re-expressed so that ``q_ref`` goes
on without a jump. The plan lives in the stance frame W of the start; the stance foot's pose
in W is tracked by kinematic odometry (each new stance foot's pose from the last one and the
measured relative pose of the feet), and every reference is the plan seen from there: a foot
placed a few millimetres off is corrected by the next step instead of shifting the rest of
the walk. Single support is a state of the controller (`WholeBodyController.set_support`: the
sag model loads the stance leg only) and the planned CoM acceleration goes to the sag model
(the contact force at the ZMP, not under the CoM). The ZMP regulator runs throughout
(damping the CoM's velocity error, in single and double support).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from wbc.exceptions import WalkingError
from wbc.plots.walk import walk_figures
from wbc.scenarios.kind import ScenarioError, ScenarioKind, param, vector
from wbc.scenarios.metrics import targets_of
from wbc.scenarios.walk_metrics import walk_metrics
from wbc.scenarios.walk_reach import (
    CARRY_FRAMES,
    HAND_FRAME,
    REACH_START,
    REACH_TIME,
    CarryWhileWalking,
    WorldReach,
)
from wbc.walking import StepBounds, StepCommand, WalkPattern, load_footsteps, plan_footsteps

#: [s] the plan starts this long after the controller (the start fade from the settled
#: command is over by then)
WALK_START = 1.0
#: [s] a walk's run goes on this long after the plan's end (it must end standing still)
AFTER_WALK = 1.0
#: [s] at a support switch the CoM target, re-expressed on the measured pose of the new stance
#: foot, differs from the plan's by where that foot landed: the difference fades out over this
REANCHOR_TIME = 0.3
#: [s] the swing foot's reference runs this far ahead of the plan: what the servos lag behind
#: a moving foot beyond the velocity lead, so that the foot itself touches down on time
#: (measured, docs/walking.md: 0.02 / 0.04 / 0.06 / 0.08 / 0.1 s give 8.6 / 7.6 / 6.4 / 6.0 /
#: 6.3 mm ZMP vs plan RMS on the straight walk; from 0.08 s the sideways walk falls)
SWING_LEAD = 0.06
#: the new stance foot becomes the stack's reference once it carries this share of the
#: measured weight (or at the other foot's lift-off at the latest): a foot that touched down
#: is then flat on the floor
SWITCH_SHARE = 0.5
#: support phase codes of the log's ``support`` column
SUPPORT_CODES = {"double": 0.0, "left": 1.0, "right": 2.0}


@dataclass(frozen=True)
class WalkParams:
    """A footstep command (or a file) and the swing; see `wbc.walking.StepCommand`."""

    steps: int = param(12, "steps (a closing step that brings the feet side by side follows, "
                       "not counted)", "", 0, 400)
    step_length: float = param(0.05, "forward per step (- backward)", "m", -0.1, 0.1)
    lateral: float = param(0.0, "sideways per step (+ left)", "m", -0.1, 0.1)
    turn: float = param(0.0, "yaw per step (+ counter-clockwise)", "rad", -0.6, 0.6)
    step_time: float = param(0.8, "one step: double then single support (the simulated HOAP-3 "
                             "walks 0.35-0.8 s; 0.8 s tracks the plan best, docs/walking.md)",
                             "s", 0.2, 5.0, strict=True)
    double_support: float = param(0.2, "fraction of a step in double support", "", 0.05, 0.9)
    swing_height: float = param(0.02, "top of the swing foot above the floor", "m", 0.0, 0.06)
    footsteps: str = param("", "footstep file (CSV or YAML: foot, x, y, yaw, time in the stance "
                           "frame); replaces the command", "")
    reach: tuple[float, ...] | None = vector(None, "a point X,Y,Z fixed in the stance frame of "
                                             "the start that the left hand holds while walking",
                                             "m", -1.0, 1.0)
    payload: float = param(0.0, "a payload welded to both hands, unknown to the controller, "
                           "carried while walking", "kg", 0.0, 2.0)
    payload_at: float = param(0.5, "time the payload is attached", "s", 0.0, 1e6)


class WalkDriver:
    """The walk of one run: the plan, and the hook that feeds the stack every tick."""

    def __init__(self, loop: Any, p: WalkParams):
        self.loop = loop
        ctrl = loop.ctrl
        self.ctrl = ctrl
        kin = ctrl.kin
        if kin.reference_foot != "left":
            raise ScenarioError("a walk starts with the left foot as the stack's reference")
        self.com = ctrl.task("com")
        self.feet = ctrl.task("feet")
        self.com.align_to_support = None  # the plan starts where the CoM is
        # the plan is feasible by its bounds: a CoM that trails it by a few millimetres is the
        # servos' lag, not a reference out of reach, and holding it back 1 mm ahead of the CoM
        # (the default governor, docs/limits.md) made sideways walks fall
        self.com.max_error = None
        self.com.reference = self._com_reference
        # the stance frame W from the measured feet: origin midway between the sole centres
        R_r, p_r = kin.relative_foot_pose()
        yaw_r = math.atan2(R_r[1, 0], R_r[0, 0])
        heading = 0.5 * yaw_r
        mid = 0.5 * p_r[:2]
        c, s = math.cos(heading), math.sin(heading)
        self._W = (mid, np.array([[c, -s], [s, c]]), heading)  # W in the left sole frame

        def in_w(xy: np.ndarray, yaw: float) -> tuple[float, float, float]:
            v = self._W[1].T @ (np.asarray(xy[:2]) - mid)
            return float(v[0]), float(v[1]), yaw - heading

        left, right = in_w(np.zeros(2), 0.0), in_w(p_r[:2], yaw_r)
        def to_w(q: np.ndarray) -> np.ndarray:
            return np.array([*in_w(q[:2], 0.0)[:2], q[2]])

        self.reach = None if p.reach is None else WorldReach(ctrl, np.array(p.reach), to_w)
        self.carry = None
        if p.payload > 0:
            self.carry = CarryWhileWalking(ctrl, to_w(kin.com()), 0.0, to_w, loop.robot.total_mass)
        # frame tasks with an orientation (the pelvis) turn with the walk: their targets in W
        self._turning = []
        for task in ctrl.tasks:
            if getattr(task, "mode", None) in ("orientation", "pose") and task.R_desired is not None:
                velocity = np.zeros(task.dim)
                self._turning.append((task, _rz(-heading) @ task.R_desired, velocity,
                                      2 if task.mode == "orientation" else 5))
        com = kin.com()
        c0 = in_w(com[:2], 0.0)[:2]
        self.com_height = float(com[2])
        spacing = float(np.hypot(left[0] - right[0], left[1] - right[1]))
        bounds = StepBounds.from_robot(loop.robot, nominal_width=spacing)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if p.footsteps:
                path = Path(p.footsteps)
                if not path.is_file():
                    raise ScenarioError(f"footstep file {path} does not exist")
                plan = load_footsteps(path, left, right, bounds)
            else:
                plan = plan_footsteps(StepCommand(p.steps, p.step_length, p.lateral, p.turn,
                                                  p.step_time, p.double_support),
                                      left, right, bounds)
        self.clipped = [str(w.message) for w in caught]
        for text in self.clipped:
            print(f"walk: {text}")
        self.plan = plan
        try:
            self.pattern = WalkPattern(plan, self.com_height, ctrl.dt, c0,
                                       swing_height=p.swing_height, robot=loop.robot, q=kin.q)
        except WalkingError as exc:  # the cart-table plan alone
            print(f"walk: no multibody correction of the CoM plan: {exc}")
            self.pattern = WalkPattern(plan, self.com_height, ctrl.dt, c0, swing_height=p.swing_height)
        lands = [plan.t_start] + [step.t_land for step in plan.steps[:-1]]
        ds = [step.t_lift - t for step, t in zip(plan.steps, lands, strict=True)]
        self.switch_after = 0.5 * min(ds) if ds else 0.0  # [s] after the stance foot changes
        self.t0 = WALK_START
        self.swing_lead = SWING_LEAD
        # per-tick state
        self._pos, self._vel, self._acc = np.zeros(3), np.zeros(3), np.zeros(3)
        self._pos[2] = self.com_height
        self._p_rel, self._v_rel = np.zeros(3), np.zeros(6)
        self._off_p, self._off_r = np.zeros(3), np.zeros(3)  # measured − planned relative pose
        self._off_lift: tuple[np.ndarray, np.ndarray] | None = None
        self._pending: float | None = None
        self._capture: str | None = "start"  # why the relative pose is to be re-captured
        self._support = "double"
        self._step = -1  # the step of the current (or last) swing
        self._com_off = np.zeros(2)  # the CoM target's re-anchoring offset, and its start
        self._com_off_t = -math.inf
        self._stance_w = left  # the reference (stance) foot's pose in W: kinematic odometry
        self._a_pos = np.zeros(2)
        self._q_prev = ctrl.q_ref.copy()
        self._dq = np.zeros_like(self._q_prev)  # buffers of the tick: no allocation per call
        self._R, self._Rh = np.eye(3), np.eye(3)
        self.dq_max = 0.0  # largest per-tick command change since the last log row [rad]
        self.switched = False  # a reference switch since the last log row
        self.placement: list[float] = []  # [m] each landing's position error, relative
        self.placement_new = math.nan
        self.zmp_plan_s = np.zeros(2)  # the planned ZMP in the stance sole frame

    # ----- the plan, in the stance sole's frame ----------------------------------------
    def _anchor(self) -> tuple[np.ndarray, float, float, float]:
        """The stance foot's pose in W by the kinematic odometry: position, yaw, cos, sin."""
        x, y, yaw = self._stance_w
        self._a_pos[0], self._a_pos[1] = x, y
        return self._a_pos, yaw, math.cos(yaw), math.sin(yaw)

    def _odometry(self) -> None:
        """The other foot's pose in W, from the stance foot's and the measured relative pose
        of the feet: it becomes the stance foot."""
        R, p = self.ctrl.kin.relative_foot_pose()
        x, y, yaw = self._stance_w
        c, s = math.cos(yaw), math.sin(yaw)
        self._stance_w = (x + c * p[0] - s * p[1], y + s * p[0] + c * p[1],
                          yaw + math.atan2(R[1, 0], R[0, 0]))

    def _share(self, side: str) -> float:
        """The share of the measured weight on ``side`` (last tick's sensors; 0.5 unknown)."""
        zmp = self.ctrl.info.zmp
        if zmp is None:
            return 0.5
        total = zmp.w_left + zmp.w_right
        if not total > 0:
            return 0.5
        return (zmp.w_left if side == "left" else zmp.w_right) / total

    def _com_reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self._pos, self._vel

    def __call__(self, t: float) -> None:
        ctrl = self.ctrl
        step = np.subtract(ctrl.q_ref, self._q_prev, out=self._dq)
        self.dq_max = max(self.dq_max, float(np.abs(step, out=step).max()))
        self._q_prev[:] = ctrl.q_ref
        s = self.pattern.sample(t - self.t0)
        if s.stance != ctrl.reference_foot:  # a new stance foot: switch in double support,
            if self._pending is None:           # once it carries half the weight
                self._pending = t
            if s.support != "double" or (t - self._pending >= self.switch_after
                                         and self._share(s.stance) >= SWITCH_SHARE):
                self._odometry()
                ctrl.set_reference_foot(s.stance)
                self._com_off[:] = self.com.desired[:2]  # minus the plan's, below
                self._com_off_t = t
                self._pending = None
                self._capture = "switch"
                self.switched = True
        stance = ctrl.reference_foot
        swing = "right" if stance == "left" else "left"
        a_pos, a_yaw, c, sn = self._anchor()
        dx, dy = s.com[0] - a_pos[0], s.com[1] - a_pos[1]
        self._pos[0], self._pos[1] = c * dx + sn * dy, -sn * dx + c * dy
        vx, vy = s.com_vel
        self._vel[0], self._vel[1] = c * vx + sn * vy, -sn * vx + c * vy
        if self.carry is not None:  # robot and payload over the plan
            self.carry.com_offset(self._pos, self._pos)
        if self._com_off_t == t:  # the switch of this tick: the offset that keeps the target
            self._com_off -= self._pos[:2]
        w, dw = _fade((t - self._com_off_t) / REANCHOR_TIME)
        self._pos[:2] += w * self._com_off
        self._vel[:2] += (dw / REANCHOR_TIME) * self._com_off
        ax, ay = s.com_acc
        self._acc[0], self._acc[1] = c * ax + sn * ay, -sn * ax + c * ay
        ctrl.set_com_acceleration(self._acc)
        zx, zy = s.zmp[0] - a_pos[0], s.zmp[1] - a_pos[1]
        self.zmp_plan_s[:] = (c * zx + sn * zy, -sn * zx + c * zy)
        # the swing foot's planned pose relative to the stance foot's
        ahead = self.pattern.sample_foot(t - self.t0 + self.swing_lead, swing)
        f_pos, f_yaw, f_vel, f_rate = ahead
        ex, ey = f_pos[0] - a_pos[0], f_pos[1] - a_pos[1]
        p = self._p_rel
        p[0], p[1], p[2] = c * ex + sn * ey, -sn * ex + c * ey, f_pos[2]
        yaw = f_yaw - a_yaw
        R = _rz(yaw, self._R)
        v = self._v_rel
        v[0], v[1], v[2] = c * f_vel[0] + sn * f_vel[1], -sn * f_vel[0] + c * f_vel[1], f_vel[2]
        v[3:] = 0.0
        v[5] = f_rate
        single = s.support != "double"
        if (s.support if single else None) != ctrl.support:
            ctrl.set_support(s.support if single else None)
        if single and self._support == "double":  # lift-off: the offset fades over the swing
            self._off_lift = (self._off_p.copy(), self._off_r.copy())
            self._step += 1
        if not single and self._support != "double":  # touch-down: hold where it landed
            self._capture = "landing"
        self._support = s.support
        if self._capture is not None and not single:
            # where the foot stands against the plan: x, y and yaw only (z and tilt stay the
            # plan's: flat on the floor, also for a foot that touched down late)
            R_m, p_m = ctrl.kin.relative_foot_pose()
            self._off_p[:2] = p_m[:2] - p[:2]
            self._off_p[2] = 0.0
            self._off_r[:2] = 0.0
            self._off_r[2] = math.atan2(R_m[1, 0], R_m[0, 0]) - yaw
            if self._capture == "landing":  # where it landed against the plan, relative
                self.placement_new = float(np.hypot(*self._off_p[:2]))
                self.placement.append(self.placement_new)
            self._capture = None
        if single and self._off_lift is not None:
            step = self.plan.steps[self._step]
            u = (t - self.t0 - step.t_lift) / (step.t_land - step.t_lift)
            w, dw = _fade(u)
            dw /= step.t_land - step.t_lift
            self._off_p[:] = w * self._off_lift[0]
            self._off_r[:] = w * self._off_lift[1]
            v[:3] += dw * self._off_lift[0]
            v[3:] += dw * self._off_lift[1]
        self.feet.set_reference(p + self._off_p, pin.exp3(self._off_r) @ R, v)
        if self.reach is not None:
            self.reach.update(t, a_pos, a_yaw)
        # the walk's heading: midway between the planned feet's yaws
        feet = s.feet
        heading = 0.5 * (feet["left"].yaw + feet["right"].yaw)
        rate = 0.5 * (feet["left"].yaw_rate + feet["right"].yaw_rate)
        if self.carry is not None:
            self.carry.update(t, s.com, s.com_vel, heading, rate, a_pos, a_yaw)
        if self._turning:  # orientation targets turn with it, seen from the stance foot
            Rh = _rz(heading - a_yaw, self._Rh)
            for task, R_w, velocity, row in self._turning:
                velocity[row] = rate
                task.set_target(rotation=Rh @ R_w, velocity=velocity)


def _rz(yaw: float, out: np.ndarray | None = None) -> np.ndarray:
    """The rotation by ``yaw`` about z (into ``out`` if given)."""
    c, s = math.cos(yaw), math.sin(yaw)
    if out is not None:
        out[0, 0], out[0, 1], out[1, 0], out[1, 1] = c, -s, s, c
        return out
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _fade(u: float) -> tuple[float, float]:
    """``(1 − smoothstep(u), d/du)`` on [0, 1]."""
    u = min(max(u, 0.0), 1.0)
    return 1.0 - u * u * (3.0 - 2.0 * u), -6.0 * u * (1.0 - u)


class Walk(ScenarioKind):
    """A footstep plan walked with the continuous stack; ends standing still."""

    name = "walk"
    description = "walk (footsteps from a command or a file)"
    default_duration = 0.0  # from the plan: see `duration_for`
    stance = "walk"
    Params = WalkParams
    log_columns = ("base_x", "base_y", "base_yaw", "zmp_ref_x", "zmp_ref_y", "zmp_x", "zmp_y",
                   "com_plan_x", "com_plan_y", "com_w_x", "com_w_y", "lfoot_x", "lfoot_y",
                   "rfoot_x", "rfoot_y", "support", "mid_plan_x", "mid_plan_y",
                   "zmp_plan_s_x", "zmp_plan_s_y", "zmp_s_x", "zmp_s_y", "dq_ref_tick",
                   "ref_switch", "placement_err", "lplan_x", "lplan_y", "lplan_yaw", "rplan_x",
                   "rplan_y", "rplan_yaw", "lfoot_yaw", "rfoot_yaw", "reach_err",
                   "payload_est")

    def validate(self, sc: Any) -> None:
        super().validate(sc)
        p = self.params(sc)
        if p.footsteps and not Path(p.footsteps).is_file():
            raise ScenarioError(f"footstep file {p.footsteps} does not exist")
        if not float(p.steps).is_integer():
            raise ScenarioError(f"steps must be a whole number, got {p.steps}")

    def duration_for(self, params: Any) -> float:
        """The plan's length (its timing does not depend on the robot) and 1 s standing."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            plan = (load_footsteps(params.footsteps) if params.footsteps else
                    plan_footsteps(StepCommand(params.steps, params.step_length, params.lateral,
                                               params.turn, params.step_time,
                                               params.double_support)))
        return round(WALK_START + plan.t_end + AFTER_WALK, 3)

    def start(self, loop: Any) -> None:
        p = self.params(loop.scenario)
        driver = WalkDriver(loop, p)
        end = WALK_START + driver.pattern.t_end + AFTER_WALK
        if loop.scenario.duration < end - 1e-9:
            raise ScenarioError(f"this walk needs a run of {end:.2f} s (the plan ends at "
                                f"{WALK_START + driver.pattern.t_end:.2f} s, then {AFTER_WALK:g} s "
                                f"standing), got {loop.scenario.duration:g} s")
        if loop.supervisor is not None:  # the weight goes from foot to foot by design
            lands = [driver.plan.t_start, *(step.t_land for step in driver.plan.steps)]
            loop.supervisor.limit_cycle.expect_steps(float(np.max(np.diff(lands), initial=0.0)))
        if p.payload > 0:
            from wbc.sim.loads import LoadedRobot, Payload

            loop.bot = LoadedRobot(loop.bot, loop.sim, payload=Payload(
                p.payload, CARRY_FRAMES, loop.t_start + p.payload_at))
        loop.hooks.append(driver)
        loop.extra["walk"] = driver
        loop.extra["world"] = _world_frame(loop)

    def log_row(self, loop: Any, row: Any, index: dict[str, int]) -> None:
        walk_log_row(loop, row, index)

    def contact_expected(self, sc: Any, t: Any) -> Any:
        return None  # a walk lifts its feet by design: the lift-off metric is not for it

    def metrics(self, sc: Any, log: Any) -> dict[str, Any]:
        out = walk_metrics(log)
        if self.params(sc).payload > 0:
            estimate = log.col("payload_est")
            out["payload_estimate_kg"] = float(estimate[-1]) if estimate.size else None
        if self.params(sc).reach is not None:
            t, err = log.col("time"), log.col("reach_err")
            held = (t >= REACH_START + REACH_TIME + 0.5) & np.isfinite(err)
            out["reach_err_max_m"] = float(err[held].max()) if held.any() else None
            out["reach_err_rms_m"] = float(np.sqrt(np.mean(err[held] ** 2))) if held.any() else None
        return out

    def targets(self, sc: Any, summary: dict[str, Any]) -> dict[str, Any]:
        """A walk's own targets (issue 13): the measured ZMP within 10 mm RMS of the plan, every
        foot placed within 5 mm, ≥ 90 % of the planned distance and turn, no jump of ``q_ref``
        at the support switches (≤ 1.5 × its largest change elsewhere)."""
        items = [("zmp_track_rms_m", summary.get("zmp_track_rms_m"), 0.010),
                 ("foot_placement_err_max_m", summary.get("foot_placement_err_max_m"), 0.005)]
        if summary.get("distance_ratio") is not None:
            items.append(("distance_ratio", summary["distance_ratio"], 0.9))
        planned_yaw = summary.get("planned_yaw_change_rad") or 0.0
        if abs(planned_yaw) > 0.01:
            items.append(("yaw_ratio", summary["yaw_change_rad"] / planned_yaw, 0.9))
        at, elsewhere = (summary.get("dq_ref_max_rad_at_switch"),
                         summary.get("dq_ref_max_rad_elsewhere"))
        if at is not None and elsewhere:
            items.append(("dq_ref_switch_ratio", at / elsewhere, 1.5))
        return targets_of(items, at_least=("distance_ratio", "yaw_ratio"))

    def figures(self, log: dict[str, Any], out: Path) -> list[str]:
        return walk_figures(log, out)


def _world_frame(loop: Any) -> tuple[np.ndarray, np.ndarray]:
    """The stance frame W in the simulation's world (from the true sole poses at the start):
    (origin (3,), rotation (3, 3))."""
    R_l, p_l = loop.sim.site_pose(loop.robot.feet["left"].sole_frame)
    R_r, p_r = loop.sim.site_pose(loop.robot.feet["right"].sole_frame)
    yaw = 0.5 * (math.atan2(R_l[1, 0], R_l[0, 0]) + math.atan2(R_r[1, 0], R_r[0, 0]))
    origin = 0.5 * (p_l + p_r)
    origin[2] = 0.0
    return origin, _rz(yaw)


def walk_log_row(loop: Any, row: Any, ix: dict[str, int]) -> None:
    """The walk's columns of one ``log.csv`` row: world quantities in the stance frame W."""
    walk, sim, ctrl = loop.extra["walk"], loop.sim, loop.ctrl
    origin, Rw = loop.extra["world"]

    def w(p: np.ndarray) -> np.ndarray:
        return Rw.T @ (p - origin)

    pos, quat = sim.base_pose()
    b = w(pos)
    Rb = Rw.T @ pin.Quaternion(quat[0], quat[1], quat[2], quat[3]).toRotationMatrix()
    row[ix["base_x"]], row[ix["base_y"]] = b[0], b[1]
    row[ix["base_yaw"]] = math.atan2(Rb[1, 0], Rb[0, 0])
    s = walk.pattern.sample(loop.t - walk.t0)
    row[ix["zmp_ref_x"]], row[ix["zmp_ref_y"]] = s.zmp
    row[ix["com_plan_x"]], row[ix["com_plan_y"]] = s.com
    row[ix["mid_plan_x"]] = 0.5 * (s.feet["left"].pos[0] + s.feet["right"].pos[0])
    row[ix["mid_plan_y"]] = 0.5 * (s.feet["left"].pos[1] + s.feet["right"].pos[1])
    c = w(sim.com_world())
    row[ix["com_w_x"]], row[ix["com_w_y"]] = c[0], c[1]
    row[ix["support"]] = SUPPORT_CODES[s.support]
    zmp = ctrl.info.zmp
    soles = {}
    for side, key, plan in (("left", "lfoot", "lplan"), ("right", "rfoot", "rplan")):
        R, p = sim.site_pose(loop.robot.feet[side].sole_frame)
        soles[side] = (R, p)
        q = w(p)
        Rs = Rw.T @ R
        row[ix[f"{key}_x"]], row[ix[f"{key}_y"]] = q[0], q[1]
        row[ix[f"{key}_yaw"]] = math.atan2(Rs[1, 0], Rs[0, 0])
        foot = s.feet[side]
        row[ix[f"{plan}_x"]], row[ix[f"{plan}_y"]] = foot.pos[0], foot.pos[1]
        row[ix[f"{plan}_yaw"]] = foot.yaw
    if zmp is not None and zmp.valid:
        total, acc = 0.0, np.zeros(3)
        for side, valid, wgt, local in (("left", zmp.left_valid, zmp.w_left, zmp.zmp_left),
                                        ("right", zmp.right_valid, zmp.w_right, zmp.zmp_right)):
            if valid and wgt > 0:
                R, p = soles[side]
                acc += wgt * (p + R[:, :2] @ local)
                total += wgt
        if total > 0:
            g = w(acc / total)
            row[ix["zmp_x"]], row[ix["zmp_y"]] = g[0], g[1]
        zs = stance_zmp(ctrl)
        if zs is not None:
            row[ix["zmp_s_x"]], row[ix["zmp_s_y"]] = zs
    else:
        row[ix["zmp_x"]] = row[ix["zmp_y"]] = row[ix["zmp_s_x"]] = row[ix["zmp_s_y"]] = np.nan
    row[ix["zmp_plan_s_x"]], row[ix["zmp_plan_s_y"]] = walk.zmp_plan_s
    if walk.reach is not None:  # the hand tip's distance to the world point (ground truth)
        hand = w(sim.site_pose(HAND_FRAME)[1])
        row[ix["reach_err"]] = float(np.linalg.norm(hand - walk.reach.point_w))
    if walk.carry is not None:
        row[ix["payload_est"]] = walk.carry.payload
    row[ix["dq_ref_tick"]] = walk.dq_max
    row[ix["ref_switch"]] = float(walk.switched)
    row[ix["placement_err"]] = walk.placement_new
    walk.dq_max, walk.switched, walk.placement_new = 0.0, False, math.nan


def stance_zmp(ctrl: Any) -> np.ndarray | None:
    """The measured ZMP (x, y) [m] in the reference (stance) sole frame, from each foot's ZMP
    and the kinematics; None without a valid measurement."""
    zmp = ctrl.info.zmp
    if zmp is None or not zmp.valid:
        return None
    kin = ctrl.kin
    total, acc = 0.0, np.zeros(3)
    for side, valid, wgt, local in (("left", zmp.left_valid, zmp.w_left, zmp.zmp_left),
                                    ("right", zmp.right_valid, zmp.w_right, zmp.zmp_right)):
        if valid and wgt > 0:
            R, p = kin.sole_pose(side)
            acc += wgt * (p + R[:, :2] @ local)
            total += wgt
    return acc[:2] / total if total > 0 else None

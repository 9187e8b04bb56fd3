"""The walking pattern: every planned quantity of a footstep plan on one time grid, to sample.

`WalkPattern` computes once, before walking, on a ``dt`` grid (1 ms: the control period): the
ZMP reference (`wbc.walking.zmp_plan`), the CoM that realises it (`wbc.walking.preview`), the
support phase and each foot's sole-centre pose and velocity (on the floor, or its swing from
`wbc.walking.swing`). The control loop then calls `WalkPattern.sample` every tick: an index
into the precomputed table, copied into one reused `PatternSample` (no array is allocated per
call).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from wbc.exceptions import WalkingError
from wbc.model.robot import RobotModel
from wbc.validation import real
from wbc.walking.footsteps import SIDES, FootstepPlan, other_side
from wbc.walking.geometry import midpoint, wrap
from wbc.walking.multibody import multibody_zmp
from wbc.walking.preview import GRAVITY, PreviewController
from wbc.walking.swing import swing_trajectory
from wbc.walking.zmp_plan import zmp_reference

__all__ = ["FootSample", "PatternSample", "WalkPattern"]

SUPPORTS = ("double", "left", "right")
#: columns of the packed table: com 0:2, com_vel 2:4, com_acc 4:6, zmp 6:8, then per foot
#: (left from 8, right from 16) pos +0:3, vel +3:6, yaw +6, yaw_rate +7
_FOOT = {"left": 8, "right": 16}
_WIDTH = 24


@dataclass(eq=False)
class FootSample:
    """One foot at one tick: sole-centre ``pos`` (3,) [m], ``yaw`` [rad], ``vel`` (3,) [m/s],
    ``yaw_rate`` [rad/s]. Unpacks as ``pos, yaw, vel, yaw_rate = foot``."""

    pos: np.ndarray
    yaw: float
    vel: np.ndarray
    yaw_rate: float

    def __iter__(self) -> Iterator:
        return iter((self.pos, self.yaw, self.vel, self.yaw_rate))


@dataclass(eq=False)
class PatternSample:
    """The plan at one tick ``t`` [s]: CoM ``com``, ``com_vel``, ``com_acc`` (2,) and ``zmp``
    (2,) in the stance frame; ``support`` (``"double"``, ``"left"``, ``"right"``: the foot
    standing alone); ``stance``: the foot in single support, or in double support the one that
    will be (or, after the last step, was) the stance foot; ``feet``: side -> `FootSample`;
    ``t_end``: the end of the plan."""

    t: float
    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    zmp: np.ndarray
    support: str
    stance: str
    feet: dict[str, FootSample]
    t_end: float


class WalkPattern:
    """The nominal walk of ``plan`` for a CoM at height ``com_height`` [m], on a ``dt`` grid.

    ``initial_com`` (x, y) [m] (None: midway between the initial feet) is where the CoM stands,
    at rest, at ``plan.t_start``. ``swing_height`` [m]: the swing feet's top; ``margin`` [m]:
    the ZMP reference's least distance to the support polygon's edge (checked); ``transition``:
    the ZMP's shape in double support (see `zmp_reference`); ``horizon`` [s]: the preview.
    With ``robot`` and its joints ``q`` at the start, the second stage of Kajita et al. (2003):
    the multibody ZMP of the planned motion (`multibody_zmp`, kept in ``zmp_multibody``), its
    error against the reference through the same preview controller, added to the CoM.

    The tables are public (read-only by convention): ``t`` (N,), ``zmp``, ``com``, ``com_vel``,
    ``com_acc`` (N, 2), ``support_code`` and ``stance_code`` (N,) (indices into ``SUPPORTS``
    and ``SIDES``), ``foot_pos[side]`` (N, 3), ``foot_vel[side]`` (N, 3), ``foot_yaw[side]``
    (N,) (continuous, not wrapped), ``foot_yaw_rate[side]`` (N,).
    """

    def __init__(
        self,
        plan: FootstepPlan,
        com_height: float,
        dt: float = 0.001,
        initial_com: Sequence[float] | None = None,
        *,
        swing_height: float = 0.02,
        margin: float = 0.0,
        transition: str = "smooth",
        horizon: float = 1.6,
        g: float = GRAVITY,
        robot: RobotModel | None = None,
        q: np.ndarray | None = None,
    ):
        if not isinstance(plan, FootstepPlan):
            raise WalkingError(f"plan must be a FootstepPlan, got {type(plan).__name__}")
        self.plan = plan
        self.swing_height = real(swing_height, "swing_height", WalkingError, minimum=0.0, unit="m")
        self.preview = PreviewController(com_height, dt, horizon, g=g)
        self.dt = self.preview.dt
        self.t, zmp = zmp_reference(plan, self.dt, margin, transition=transition)
        n = self.t.shape[0]
        c0 = np.array(midpoint(plan.left, plan.right)[:2] if initial_com is None else initial_com, float)
        if c0.shape != (2,) or not np.all(np.isfinite(c0)):
            raise WalkingError(f"initial_com must be a finite (x, y), got {initial_com!r}")
        self._data = np.zeros((n, _WIDTH))
        d = self._data
        d[:, 6:8] = zmp
        d[:, 0:2], d[:, 2:4], d[:, 4:6] = self.preview.com_trajectory(zmp, c0)
        self.zmp, self.com, self.com_vel, self.com_acc = d[:, 6:8], d[:, 0:2], d[:, 2:4], d[:, 4:6]
        self.support_code, self.stance_code = self._phases(n)
        self._fill_feet()
        self.foot_pos = {s: d[:, _FOOT[s]:_FOOT[s] + 3] for s in SIDES}
        self.foot_vel = {s: d[:, _FOOT[s] + 3:_FOOT[s] + 6] for s in SIDES}
        self.foot_yaw = {s: d[:, _FOOT[s] + 6] for s in SIDES}
        self.foot_yaw_rate = {s: d[:, _FOOT[s] + 7] for s in SIDES}
        self.zmp_multibody: np.ndarray | None = None
        if robot is not None:
            if q is None:
                raise WalkingError("the multibody stage needs the robot's joints q at the start")
            feet = {s: (self.foot_pos[s], self.foot_yaw[s]) for s in SIDES}
            self.zmp_multibody = multibody_zmp(robot, q, self.t, self.com, feet)
            for col, part in zip((0, 2, 4), self.preview.com_trajectory(zmp - self.zmp_multibody,
                                                                         np.zeros(2)), strict=True):
                d[:, col:col + 2] += part
        self._buf = np.zeros(_WIDTH)
        b = self._buf
        feet = {s: FootSample(b[_FOOT[s]:_FOOT[s] + 3], 0.0, b[_FOOT[s] + 3:_FOOT[s] + 6], 0.0)
                for s in SIDES}
        self._foot = FootSample(np.zeros(3), 0.0, np.zeros(3), 0.0)
        self._sample = PatternSample(0.0, b[0:2], b[2:4], b[4:6], b[6:8], "double", "left", feet,
                                     self.t_end)

    @property
    def t_start(self) -> float:
        """Start of the plan [s]."""
        return float(self.t[0])

    @property
    def t_end(self) -> float:
        """End of the plan [s] (the last grid time)."""
        return float(self.t[-1])

    def _phases(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        support = np.zeros(n, dtype=np.int8)
        stance = np.zeros(n, dtype=np.int8)
        lo = 0
        for step in self.plan.steps:
            code = SIDES.index(other_side(step.side))
            i_lift, i_land = np.searchsorted(self.t, [step.t_lift - 1e-9, step.t_land - 1e-9])
            support[i_lift:i_land] = 1 + code
            stance[lo:i_land] = code
            stance[i_land:] = code
            lo = i_land
        return support, stance

    def _fill_feet(self) -> None:
        d = self._data
        for side in SIDES:
            k = _FOOT[side]
            pose = self.plan.left if side == "left" else self.plan.right
            d[:, k:k + 2] = pose[:2]
            d[:, k + 6] = pose[2]
            for step in self.plan.steps:
                if step.side != side:
                    continue
                end = (step.x, step.y, pose[2] + wrap(step.yaw - pose[2]))
                swing = swing_trajectory(pose, end, step.t_lift, step.t_land, self.swing_height)
                i_lift = int(np.searchsorted(self.t, step.t_lift - 1e-9))
                pos, vel, _ = swing.evaluate(self.t[i_lift:])
                d[i_lift:, k:k + 3] = pos[:, :3]
                d[i_lift:, k + 3:k + 6] = vel[:, :3]
                d[i_lift:, k + 6] = pos[:, 3]
                d[i_lift:, k + 7] = vel[:, 3]
                pose = end

    def index(self, t: float) -> int:
        """The grid index nearest ``t`` (clamped to the plan: before the start the first tick,
        after the end the last)."""
        return bisect_grid(self.t, t)

    def sample_foot(self, t: float, side: str) -> FootSample:
        """One foot's planned sole pose at the grid time nearest ``t`` (clamped): the same
        `FootSample` every call, overwritten by the next (a separate buffer from `sample`'s)."""
        i = self.index(t)
        k = _FOOT[side]
        row = self._data[i]
        foot = self._foot
        foot.pos[:] = row[k:k + 3]
        foot.vel[:] = row[k + 3:k + 6]
        foot.yaw = float(row[k + 6])
        foot.yaw_rate = float(row[k + 7])
        return foot

    def sample(self, t: float) -> PatternSample:
        """The plan at the grid time nearest ``t`` (clamped to ``[t_start, t_end]``).

        Cheap: one row copy into a preallocated buffer. The returned `PatternSample` (and its
        arrays and `FootSample`\\ s) is the same object every call, overwritten by the next
        call: copy what must outlive the tick.
        """
        i = self.index(t)
        self._buf[:] = self._data[i]
        s = self._sample
        s.t = float(self.t[i])
        s.support = SUPPORTS[self.support_code[i]]
        s.stance = SIDES[self.stance_code[i]]
        for side in SIDES:
            foot = s.feet[side]
            foot.yaw = float(self._buf[_FOOT[side] + 6])
            foot.yaw_rate = float(self._buf[_FOOT[side] + 7])
        return s


def bisect_grid(t: np.ndarray, value: float) -> int:
    """Index of the point of the uniform grid ``t`` nearest ``value``, clamped to the grid."""
    n = t.shape[0]
    if n == 1:
        return 0
    x = (value - t[0]) / (t[1] - t[0])
    if not x > 0.0:  # also NaN
        return 0
    i = int(x + 0.5)
    return i if i < n else n - 1

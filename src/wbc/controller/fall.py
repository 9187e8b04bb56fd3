"""Fall detection (`FallDetector`, run by `wbc.controller.safety.SafetySupervisor`): the IMU's
up direction, the torso tilt, and the CoM against the support polygon of the soles on the
floor (`support_polygon`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wbc import kernels
from wbc.exceptions import SafetyConfigError
from wbc.model.robot import SIDES
from wbc.sensing import compiled as sensing_kernels
from wbc.sensing.compiled import FALL_SLOTS, fall_check, imu_up, support_check
from wbc.sensing.state import Slot

__all__ = ["GRAVITY", "FallDetector", "support_polygon"]

GRAVITY = 9.81
_SHAPE3 = (3,)
_F8 = np.dtype(np.float64)
_NO_EDGES = np.zeros((0, 5))  # `support_check` without a cached polygon
_UP = slice(FALL_SLOTS.index("up0"), FALL_SLOTS.index("up2") + 1)
_ROTATE, _KEY_L, _KEY_R, _X, _Y, _LEFT, _RIGHT = (
    FALL_SLOTS.index(name) for name in ("rotate", "key_l", "key_r", "x", "y", "left", "right"))


def support_polygon(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise, (m, 2)) of 2-D points (monotone chain)."""
    pts = sorted({(x, y) for x, y in np.asarray(points, dtype=float)[:, :2].tolist()})
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _outside(hull: np.ndarray, x: float, y: float) -> float:
    """How far (x, y) lies outside a CCW convex polygon [m] (≤ 0 inside; the largest
    half-plane distance, a lower bound of the Euclidean distance outside)."""
    worst = -math.inf
    m = len(hull)
    for i in range(m):
        ax, ay = hull[i]
        bx, by = hull[(i + 1) % m]
        ex, ey = bx - ax, by - ay
        norm = math.hypot(ex, ey)
        if norm == 0:
            continue
        d = ((x - ax) * ey - (y - ay) * ex) / norm  # > 0 to the right of a CCW edge: outside
        worst = max(worst, d)
    return worst


def _edges(hull: np.ndarray) -> np.ndarray:
    """Rows ``(ax, ay, ex, ey, |e|)``: each edge of a polygon from its vertex ``a`` to the
    next, as `_outside` walks them (for ``wbc.sensing.compiled.polygon_outside``)."""
    m = len(hull)
    out = np.zeros((m, 5))
    points = hull.tolist()  # Python floats: the same arithmetic, sooner than NumPy's scalars
    for i in range(m):
        ax, ay = points[i]
        bx, by = points[(i + 1) % m]
        ex, ey = bx - ax, by - ay
        out[i] = (ax, ay, ex, ey, math.hypot(ex, ey))
    return out


class FallDetector:
    """Detects a fall from the IMU and the kinematics of the measured posture.

    The "up" direction in the IMU frame is tracked by a complementary filter: the gyro rotates
    it every tick, the accelerometer (specific force, +g upward at rest) pulls it back with time
    constant ``tau`` [s] when its norm is within 30 % of g. Fallen: the torso tilt (IMU z from
    up) above ``max_tilt`` [rad] (with ``relative_tilt``: above the tilt the posture explains),
    or the CoM, projected along up onto the sole plane, more than
    ``com_margin`` [m] outside the support polygon of the soles on the floor, either for
    ``confirm`` [s]. Which soles are on the floor comes from the kinematics and the IMU alone
    (the soles whose lowest corner along gravity is within 2 cm of the lowest), never from the
    force sensors, which may be the faulty part. jit: the geometry in compiled calls
    (``wbc.sensing.compiled.fall_geometry``, ``polygon_outside``; None: when numba is available), the
    same to rounding, and the IMU filter (``wbc.sensing.compiled.imu_up``), bit for bit; both in
    one call (``wbc.sensing.compiled.fall_check``) when the tilt is the IMU's own and the soles
    down come from the kinematics. The tick count, the up vector, the tilt and the settings
    those calls read live in the state array ``_st`` (`FALL_SLOTS`; the supervisor's compiled
    tick counts the ticks).
    """

    _tick = Slot(FALL_SLOTS.index("tick"), int)
    max_tilt = Slot(FALL_SLOTS.index("max_tilt"))
    contact_tol = Slot(FALL_SLOTS.index("tol"))
    #: the torso tilt [rad] of the last check
    tilt = Slot(FALL_SLOTS.index("tilt"))
    #: how far the CoM lay outside the support polygon at the last check [m]
    com_outside = Slot(FALL_SLOTS.index("com_outside"))

    @property
    def up(self) -> list[float]:
        """The up direction in the IMU frame (unit)."""
        return self._st[_UP].tolist()

    @up.setter
    def up(self, value: list[float]) -> None:
        self._st[_UP] = value

    def __init__(
        self,
        robot,
        dt: float = 0.001,
        *,
        max_tilt: float = 0.5,
        com_margin: float = 0.02,
        confirm: float = 0.02,
        tau: float = 1.0,
        jit: bool | None = None,
    ):
        for name, v in (("max_tilt", max_tilt), ("com_margin", com_margin), ("confirm", confirm),
                        ("tau", tau), ("dt", dt)):
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise SafetyConfigError(f"fall detector {name} must be finite and >= 0, got {v!r}")
        self._st = np.zeros(len(FALL_SLOTS))
        self.robot = robot
        self.dt = float(dt)
        self.max_tilt = float(max_tilt)
        #: judge the IMU tilt beyond the tilt the measured posture gives the IMU frame on flat
        #: soles (a whole-body reach bends the trunk on purpose); False: the IMU tilt itself
        self.relative_tilt = False
        self.com_margin = float(com_margin)
        self.contact_tol = 0.02
        self.confirm_ticks = max(1, round(confirm / self.dt))
        self.k = min(1.0, self.dt / tau) if tau > 0 else 1.0
        length, width = robot.sole_size
        self._corners = np.array(
            [[0.5 * length, 0.5 * width], [0.5 * length, -0.5 * width],
             [-0.5 * length, -0.5 * width], [-0.5 * length, 0.5 * width]]
        )
        self._imu = robot.imu_frame
        self._R = np.zeros((3, 3))  # the IMU's rotation in the reference sole frame
        settings = {"every": self.EVERY, "h": self.dt * self.EVERY,
                    "kk": min(1.0, self.k * self.EVERY), "lo": 0.7 * GRAVITY, "hi": 1.3 * GRAVITY}
        for name, value in settings.items():
            self._st[FALL_SLOTS.index(name)] = value
        self._jit = kernels.resolve(jit)
        self.reset()

    def reset(self, accel: np.ndarray | None = None) -> None:
        """Start with up = the accelerometer direction (or IMU z)."""
        self.up = [0.0, 0.0, 1.0]
        if accel is not None:
            a = [float(v) for v in accel]
            n = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
            if math.isfinite(n) and n > 0.5 * GRAVITY:
                self.up = [a[0] / n, a[1] / n, a[2] / n]
        self.tilt = math.acos(max(-1.0, min(1.0, self.up[2])))
        self.com_outside = -math.inf
        self._count = 0
        self._tick = 0
        self._hull: dict[tuple[bool, bool], np.ndarray] = {}
        self._edges: dict[tuple[bool, bool], np.ndarray] = {}
        self._hull_age = 0
        self._key: tuple[bool, bool] = (True, True)  # the soles of the last support check
        self.reason: str | None = None

    #: the tilt and support checks run every this many ticks (the IMU filter every tick)
    EVERY = 5

    def _update_up(self, gyro: np.ndarray | None, accel: np.ndarray | None) -> None:
        u0, u1, u2 = self.up
        if (self._jit and type(gyro) is np.ndarray and type(accel) is np.ndarray
                and gyro.shape == _SHAPE3 == accel.shape and gyro.dtype == accel.dtype == _F8):
            self.up = list(imu_up(u0, u1, u2, gyro, accel, self.dt * self.EVERY,
                                  min(1.0, self.k * self.EVERY), 0.7 * GRAVITY, 1.3 * GRAVITY))
            return
        if gyro is not None:
            w0, w1, w2 = gyro.tolist() if type(gyro) is np.ndarray else (float(v) for v in gyro)
            if math.isfinite(w0 + w1 + w2):
                h = self.dt * self.EVERY  # d(up)/dt = -ω × up (a world vector in the IMU frame)
                u0, u1, u2 = (u0 - h * (w1 * u2 - w2 * u1), u1 - h * (w2 * u0 - w0 * u2),
                              u2 - h * (w0 * u1 - w1 * u0))
        if accel is not None:
            a0, a1, a2 = accel.tolist() if type(accel) is np.ndarray else (float(v) for v in accel)
            n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
            if math.isfinite(n) and 0.7 * GRAVITY < n < 1.3 * GRAVITY:
                kk = min(1.0, self.k * self.EVERY)
                k = kk / n
                u0 += k * a0 - kk * u0
                u1 += k * a1 - kk * u1
                u2 += k * a2 - kk * u2
        n = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        if math.isfinite(n) and n > 0:
            self.up = [u0 / n, u1 / n, u2 / n]

    def _feet_down(self, kin, up: np.ndarray) -> tuple[bool, bool]:
        """Which soles are on the floor, from the kinematics and the IMU alone: the ones whose
        lowest corner (along gravity) is within ``contact_tol`` of the lowest corner of both."""
        lows = []
        for side in SIDES:
            R, p = kin.sole_pose(side)
            heights = (self._corners @ R[:, :2].T + p) @ up  # the corners along gravity
            lows.append(float(heights.min()))
        low = min(lows)
        return (lows[0] - low < self.contact_tol, lows[1] - low < self.contact_tol)

    def _support(self, kin, loaded: tuple[bool, bool]) -> np.ndarray:
        """The support polygon of the ``loaded`` soles (cached, rebuilt every 100 ticks)."""
        if not any(loaded):
            loaded = (True, True)
        hull = self._hull.get(loaded)
        if hull is None or self._hull_age >= 100:
            if self._hull_age >= 100:
                self._hull.clear()
                self._edges.clear()
                self._hull_age = 0
            pts = []
            for side, use in zip(SIDES, loaded, strict=True):
                if use:
                    R, p = kin.sole_pose(side)
                    pts.append(self._corners @ R[:2, :2].T + p[:2])
            hull = support_polygon(np.vstack(pts))
            self._hull[loaded] = hull
        return hull

    def _support_edges(self, kin, loaded: tuple[bool, bool]) -> np.ndarray:
        """The edges ``(ax, ay, ex, ey, |e|)`` of `_support`'s polygon (`polygon_outside`)."""
        hull = self._support(kin, loaded)
        key = loaded if any(loaded) else (True, True)
        edges = self._edges.get(key)
        if edges is None:
            edges = _edges(hull)
            self._edges[key] = edges
        return edges

    def update(
        self,
        kin,
        gyro: np.ndarray | None,
        accel: np.ndarray | None,
        loaded: Any = None,
    ) -> str | None:
        """One tick (after the controller's kinematics update); the fall reason or None.

        Every `EVERY` ticks the IMU filter advances by ``EVERY · dt`` (the gyro held over that
        time) and the tilt and the support polygon are checked. loaded: which soles carry load,
        ``(left, right)`` or a callable returning it; None: from the kinematics and the IMU."""
        self._tick += 1
        if self._tick % self.EVERY:
            return None
        return self.check(kin, gyro, accel, loaded)

    def check(self, kin, gyro: np.ndarray | None, accel: np.ndarray | None,
              loaded: Any = None) -> str | None:
        """The check `update` runs every `EVERY` ticks (the tick already counted)."""
        if (self._jit and loaded is None and not self.relative_tilt and self._imu is not None
                and type(gyro) is np.ndarray and type(accel) is np.ndarray
                and gyro.shape == _SHAPE3 == accel.shape and gyro.dtype == accel.dtype == _F8):
            reason = self._check_compiled(kin, gyro, accel)
        else:
            reason = self._check_reference(kin, gyro, accel, loaded)
        self._count = self._count + self.EVERY if reason else 0
        if self._count >= self.confirm_ticks:
            self.reason = reason
            return reason
        return None

    def _check_compiled(self, kin, gyro: np.ndarray, accel: np.ndarray) -> str | None:
        """`_check_reference` in one call (`fall_check`) for the IMU's own tilt and the soles
        down from the kinematics; returns the reason of a fall or None."""
        ops = kin.rotation_operands(self._imu)
        R_l, p_l = kin.sole_pose("left")
        R_r, p_r = kin.sole_pose("right")
        R_f, R_ref = (kin.frame_pose(self._imu)[0], R_l) if ops is None else ops
        self._hull_age += self.EVERY
        st = self._st
        st[_ROTATE] = ops is not None
        key = self._key
        edges = self._edges.get(key) if self._hull_age < 100 else None
        if edges is None:
            edges, key = _NO_EDGES, (False, False)
        st[_KEY_L], st[_KEY_R] = key
        code = fall_check(st, gyro, accel, R_f, R_ref, kin.com(), R_l, p_l, R_r, p_r,
                          self._corners, self._R, edges)
        if code == 3:
            return f"torso tilt {self.tilt:.2f} rad > {self.max_tilt:.2f} rad (IMU)"
        if code == 0:
            return "the sole plane is more than 78 deg from horizontal"
        if code == 1:
            feet = (bool(st[_LEFT]), bool(st[_RIGHT]))
            self.com_outside = sensing_kernels.polygon_outside(
                self._support_edges(kin, feet), float(st[_X]), float(st[_Y]))
            self._key = feet if any(feet) else (True, True)
        if self.com_outside > self.com_margin:
            return (f"CoM {100 * self.com_outside:.1f} cm outside the support polygon "
                    "(projected along gravity)")
        return None

    def _check_reference(self, kin, gyro: np.ndarray | None, accel: np.ndarray | None,
                         loaded: Any) -> str | None:
        """The check of `update` by the separate steps (`fall_check` does them at once)."""
        self._update_up(gyro, accel)
        self._hull_age += self.EVERY
        up = self.up
        self.tilt = math.acos(max(-1.0, min(1.0, up[2])))
        reason = None
        excess = self.tilt
        if self.relative_tilt and self._imu is not None:  # beyond what the posture explains
            excess -= math.acos(max(-1.0, min(1.0, float(kin.frame_pose(self._imu)[0][2, 2]))))
        if excess > self.max_tilt:
            reason = (f"torso tilt {self.tilt:.2f} rad > {self.max_tilt:.2f} rad (IMU)"
                      + (" beyond the posture's" if self.relative_tilt else ""))
        elif self._imu is not None and self._jit:
            reason = self._check_support(kin, loaded)
        elif self._imu is not None:
            R_imu = kin.frame_pose(self._imu)[0]
            g = R_imu @ np.array(up)  # up in the reference sole frame
            c = kin.com()
            if g[2] > 0.2:
                s = c[2] / g[2]
                x, y = c[0] - s * g[0], c[1] - s * g[1]
                if loaded is None:
                    feet = self._feet_down(kin, g)
                else:
                    feet = tuple(loaded() if callable(loaded) else loaded)
                self.com_outside = _outside(self._support(kin, feet), x, y)
                if self.com_outside > self.com_margin:
                    reason = (f"CoM {100 * self.com_outside:.1f} cm outside the support polygon "
                              "(projected along gravity)")
            else:
                reason = "the sole plane is more than 78 deg from horizontal"
        return reason

    def _check_support(self, kin, loaded: Any) -> str | None:
        """The support check of `update` with the compiled geometry, in one call
        (`wbc.sensing.compiled.support_check`) while the soles down keep their polygon."""
        ops = kin.rotation_operands(self._imu)
        R_l, p_l = kin.sole_pose("left")
        R_r, p_r = kin.sole_pose("right")
        R_f, R_ref = (kin.frame_pose(self._imu)[0], R_l) if ops is None else ops
        key = self._key
        edges = self._edges.get(key) if loaded is None and self._hull_age < 100 else None
        if edges is None:
            edges, key = _NO_EDGES, (False, False)
        u0, u1, u2 = self.up
        code, x, y, left, right, outside = support_check(
            self._R, ops is not None, R_f, R_ref, u0, u1, u2, kin.com(), R_l, p_l, R_r, p_r, self._corners,
            self.contact_tol, edges, key[0], key[1])
        if code == 0:
            return "the sole plane is more than 78 deg from horizontal"
        if code == 1:
            if loaded is None:
                feet = (bool(left), bool(right))
            else:
                feet = tuple(loaded() if callable(loaded) else loaded)
            outside = sensing_kernels.polygon_outside(self._support_edges(kin, feet), x, y)
            self._key = feet if any(feet) else (True, True)
        self.com_outside = outside
        if self.com_outside > self.com_margin:
            return (f"CoM {100 * self.com_outside:.1f} cm outside the support polygon "
                    "(projected along gravity)")
        return None

"""ZMP of each foot from its sole force sensors, and the weighted ZMP error of both feet.

Per foot, with normal forces ``f_i ≥ 0`` [N] at sensor positions ``s_i`` [m] (sole frame, x
forward, y left, origin at the sole centre): ``ZMP = Σ f_i s_i / Σ f_i``, ``W = Σ f_i``. The
error of a foot, ``dZMP = (0, 0) − ZMP``, is rotated into the reference-foot frame and the two
are blended with ``α = W_L / (W_L + W_R)`` over the feet that are usable (see `ZmpEstimator`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from operator import mul

import numpy as np
from numpy.typing import ArrayLike

from wbc import kernels
from wbc.exceptions import InvalidGain, SensorError
from wbc.sensing import compiled as sensing_kernels
from wbc.validation import real

__all__ = ["HOAP3_SENSOR_XY", "ZmpEstimator", "ZmpMeasurement", "zmp_from_forces"]

HOAP3_SENSOR_XY: np.ndarray = np.array(
    [[0.0415, -0.0235], [0.0415, 0.0235], [-0.0415, -0.0235], [-0.0415, 0.0235]]
)
"""HOAP-3 force-sensor positions [m] about the sole centre (same for both feet), in channel
order ch0 right-front, ch1 left-front, ch2 right-back, ch3 left-back (right/left within the
foot). Read-only."""
HOAP3_SENSOR_XY.flags.writeable = False

_ABSURD_FORCE = 1e300
"""Readings above this [N] are over_range even without `max_force` (keeps sums finite)."""

_F64 = np.dtype(np.float64)
_SHAPE33 = (3, 3)
_ZERO2 = np.zeros(2)
_ZERO2.flags.writeable = False


def _positions(positions: ArrayLike, name: str) -> np.ndarray:
    """Validate sensor positions as a finite (k, 2) float array with k ≥ 3; a read-only copy."""
    p = np.array(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
        raise SensorError(f"{name}: expected shape (k, 2) with k >= 3, got {p.shape}")
    if not np.isfinite(p).all():
        raise SensorError(f"{name}: sensor positions must be finite")
    p.flags.writeable = False
    return p


def _forces(forces: ArrayLike, k: int, name: str) -> np.ndarray:
    """Return `forces` as a float array, raising `SensorError` unless its shape is (k,)."""
    try:
        f = np.asarray(forces, dtype=float)
    except (TypeError, ValueError):
        raise SensorError(f"{name}: expected {k} numbers, got {type(forces).__name__}") from None
    if f.shape != (k,):
        raise SensorError(f"{name}: expected shape ({k},), got {f.shape}")
    return f


def _rotation(R: ArrayLike | None, name: str) -> tuple[float, float, float, float] | None:
    """Entries (r00, r01, r10, r11) of a 3×3 rotation's x-y block, or None for the identity.

    Rotating [dx, dy, 0] and keeping x, y is applying this block. Raises `SensorError` on a
    wrong shape or a non-finite block.
    """
    if R is None:
        return None
    try:
        m = np.asarray(R, dtype=float)
    except (TypeError, ValueError):
        raise SensorError(f"{name}: expected a 3x3 rotation, got {type(R).__name__}") from None
    if m.shape != (3, 3):
        raise SensorError(f"{name}: expected shape (3, 3), got {m.shape}")
    r00, r01 = m[0, :2].tolist()
    r10, r11 = m[1, :2].tolist()
    if not math.isfinite(r00 + r01 + r10 + r11):
        raise SensorError(f"{name}: rotation must be finite")
    return r00, r01, r10, r11


def zmp_from_forces(forces: ArrayLike, positions: ArrayLike) -> tuple[np.ndarray, float]:
    """Centre of pressure ``Σ f_i s_i / Σ f_i`` [m] and total force ``Σ f_i`` [N].

    forces: (k,) normal forces [N]; positions: (k, 2) sensor positions [m], k ≥ 3. No checks on
    the values: when the total is not > 0 the ZMP is undefined and (0, 0) is returned.
    Raises `SensorError` on wrong shapes.
    """
    p = _positions(positions, "positions")
    f = _forces(forces, p.shape[0], "forces")
    total = float(f.sum())
    if not total > 0.0:
        return np.zeros(2), total
    return (f @ p) / total, total


@dataclass(frozen=True, slots=True)
class ZmpMeasurement:
    """One ZMP sample of both feet (arrays are read-only).

    zmp_left, zmp_right: (2,) ZMP [m] of each foot in its own sole frame, (0, 0) when not valid.
    left_valid, right_valid: the foot is loaded (W ≥ min_load) and its sensors are not faulty.
    w_left, w_right: total normal force [N] of the foot (clipped readings; 0 for a faulty foot).
    alpha: weight of the left foot's error ∈ [0, 1] (1 or 0 with one valid foot; 0.5, unused,
    with none). error: (2,) weighted ZMP error ``α dZMP_L + (1 − α) dZMP_R`` [m] in the
    reference-foot frame, zeros when `valid` is False. valid: a ZMP term exists.
    status: "ok" (both feet used), "single_support_left" / "single_support_right" (the other
    foot is unloaded), "right_faulted" / "left_faulted" (only the other foot is used because
    this one's sensors are faulty), "no_contact" (no foot loaded, no fault) or "sensor_fault"
    (no foot usable and at least one faulty). faults: e.g. ("left:nan", "right:negative");
    kinds are nan, inf (either sign), negative (finite, below −negative_tolerance) and
    over_range (finite, above max_force). The measurement of `ZmpEstimator.update_shared`
    (the controller's, ``TickInfo.zmp``) is the exception to immutability: it is overwritten
    in place by the next tick.
    """

    zmp_left: np.ndarray
    zmp_right: np.ndarray
    left_valid: bool
    right_valid: bool
    w_left: float
    w_right: float
    alpha: float
    error: np.ndarray
    valid: bool
    status: str
    faults: tuple[str, ...]


class ZmpEstimator:
    """ZMP of each foot and their weighted error, robust to lifted feet and faulty sensors.

    left_sensor_xy, right_sensor_xy: (k, 2) sensor positions [m] in each sole frame about the
    sole centre (k ≥ 3; e.g. `HOAP3_SENSOR_XY`). min_load [N] (> 0): a foot with less total
    force has no defined ZMP and drops out. negative_tolerance [N] (≥ 0): readings in
    [−tol, 0) are clipped to 0, lower ones are faults. max_force [N] (> 0) or None: readings
    above it are faults (without it, only absurd readings > 1e300 N are). Any NaN, inf, too
    negative or over-range reading drops the whole foot and is reported in
    `ZmpMeasurement.faults`; faults are never raised. Raises `SensorError` for bad positions
    and `InvalidGain` for bad thresholds. jit: the compiled estimate (None: when numba is
    available, ``kernels.resolve``), chosen here once; False is the NumPy path.
    """

    __slots__ = (
        "_k_l", "_k_r", "_limit", "_out", "_pos_l", "_pos_r", "_px_l", "_px_r", "_py_l", "_py_r",
        "_shared", "_shared_buf", "_shared_code", "jit", "max_force", "min_load",
        "negative_tolerance",
    )

    def __init__(
        self,
        left_sensor_xy: ArrayLike,
        right_sensor_xy: ArrayLike,
        min_load: float = 2.0,
        negative_tolerance: float = 0.5,
        max_force: float | None = None,
        *,
        jit: bool | None = None,
    ) -> None:
        self.jit = kernels.resolve(jit)
        self._pos_l = _positions(left_sensor_xy, "left_sensor_xy")
        self._pos_r = _positions(right_sensor_xy, "right_sensor_xy")
        self.min_load = real(min_load, "min_load", InvalidGain, minimum=0.0, strict=True, unit="N")
        self.negative_tolerance = real(negative_tolerance, "negative_tolerance", InvalidGain, minimum=0.0,
                                       unit="N")
        self.max_force = (None if max_force is None
                          else real(max_force, "max_force", InvalidGain, minimum=0.0, strict=True, unit="N"))
        self._limit = _ABSURD_FORCE if self.max_force is None else self.max_force
        self._k_l, self._k_r = self._pos_l.shape[0], self._pos_r.shape[0]
        self._px_l, self._py_l = self._pos_l[:, 0].tolist(), self._pos_l[:, 1].tolist()
        self._px_r, self._py_r = self._pos_r[:, 0].tolist(), self._pos_r[:, 1].tolist()
        self._out = np.zeros(9)
        # update_shared's measurement: its arrays are read-only views of _shared_buf, which the
        # compiled kernel overwrites; _shared_code: the kernel's code behind its flags/status
        self._shared_buf = np.zeros(9)
        values = self._shared_buf
        self._shared = ZmpMeasurement(
            _readonly(values[0:2]), _readonly(values[3:5]), False, False, 0.0, 0.0, 0.5,
            _readonly(values[7:9]), False, "no_contact", (),
        )
        self._shared_code = 0

    @property
    def left_sensor_xy(self) -> np.ndarray:
        """(k, 2) left sensor positions [m] (read-only)."""
        return self._pos_l

    @property
    def right_sensor_xy(self) -> np.ndarray:
        """(k, 2) right sensor positions [m] (read-only)."""
        return self._pos_r

    def _faults(self, f: np.ndarray, side: str) -> list[str]:
        """Fault codes of one foot's readings (empty when usable); warning-free on NaN/inf."""
        faults = []
        finite = np.isfinite(f)
        if np.isnan(f).any():
            faults.append(f"{side}:nan")
        if np.isinf(f).any():
            faults.append(f"{side}:inf")
        if (finite & (f < -self.negative_tolerance)).any():
            faults.append(f"{side}:negative")
        if (finite & (f > self._limit)).any():
            faults.append(f"{side}:over_range")
        return faults

    def _foot(
        self, f: np.ndarray, px: list[float], py: list[float], side: str, faults: list[str]
    ) -> tuple[float, float, float, bool]:
        """(ZMP x [m], ZMP y [m], W [N], valid) of one foot; appends its fault codes to `faults`.

        Plain float arithmetic: for k = 4 it is several times cheaper than numpy calls.
        """
        vals = f.tolist()
        total = sum(vals)  # finite iff no NaN/inf (Python floats never warn)
        if not (
            math.isfinite(total)
            and min(vals) >= -self.negative_tolerance
            and max(vals) <= self._limit
        ):
            found = self._faults(f, side)
            if found:
                faults.extend(found)
                return 0.0, 0.0, 0.0, False
        clipped = [v if v > 0.0 else 0.0 for v in vals]
        w = sum(clipped)
        if not w >= self.min_load:
            return 0.0, 0.0, w, False
        return sum(map(mul, clipped, px)) / w, sum(map(mul, clipped, py)) / w, w, True

    def _update_compiled(
        self, fl: np.ndarray, fr: np.ndarray, R_left: np.ndarray, R_right: np.ndarray
    ) -> ZmpMeasurement | None:
        """`update` in one compiled call (performance only, the same arithmetic) for
        fault-free readings; None when the readings need the fault analysis of `update`."""
        out = self._out
        code = sensing_kernels.zmp_estimate(
            fl, fr, self._pos_l, self._pos_r, R_left, R_right, self.negative_tolerance,
            self._limit, self.min_load, out,
        )
        if code < 0:
            return None
        _, _, wl, _, _, wr, alpha, _, _ = out.tolist()
        vl, vr = bool(code & 1), bool(code & 2)
        if vl:
            status = "ok" if vr else "single_support_left"
        else:
            status = "single_support_right" if vr else "no_contact"
        values = out.copy()  # one read-only copy, three (2,) views of it: like _vec2
        values.flags.writeable = False
        return ZmpMeasurement(
            values[0:2], values[3:5], vl, vr, wl, wr, alpha, values[7:9], vl or vr, status, (),
        )

    def __init_subclass__(cls, **kwargs: object) -> None:
        """A subclass with an ``update`` of its own and no ``update_shared``: its
        ``update_shared`` is its ``update`` (so a control loop calls the subclass's code)."""
        super().__init_subclass__(**kwargs)
        if "update" in cls.__dict__ and "update_shared" not in cls.__dict__:
            cls.update_shared = cls.update  # type: ignore[method-assign]

    def update_shared(
        self, f_left: ArrayLike, f_right: ArrayLike, R_left: ArrayLike | None = None,
        R_right: ArrayLike | None = None,
    ) -> ZmpMeasurement:
        """`update` for a control loop: the same values, but fault-free readings on the
        compiled path return the estimator's one shared measurement, **overwritten in place
        by the next call** of this method (copy what you keep beyond it). Why: building a new
        measurement costs more than the compiled estimate itself. Anything else (faults, the
        NumPy path, other input types) returns a new one, as `update` does.
        """
        fl, fr = f_left, f_right
        if not (type(fl) is np.ndarray and fl.dtype is _F64 and fl.shape == (self._k_l,)):
            fl = _forces(f_left, self._k_l, "f_left")
        if not (type(fr) is np.ndarray and fr.dtype is _F64 and fr.shape == (self._k_r,)):
            fr = _forces(f_right, self._k_r, "f_right")
        if not (  # _plain_rotation, inline
            self.jit
            and type(R_left) is np.ndarray and R_left.shape == _SHAPE33 and R_left.dtype is _F64
            and type(R_right) is np.ndarray and R_right.shape == _SHAPE33
            and R_right.dtype is _F64
        ):
            return self.update(fl, fr, R_left, R_right)
        buf = self._shared_buf
        code = sensing_kernels.zmp_estimate(
            fl, fr, self._pos_l, self._pos_r, R_left, R_right, self.negative_tolerance,
            self._limit, self.min_load, buf,
        )
        if code < 0:
            return self.update(fl, fr, R_left, R_right)
        return self.shared_measurement(code)

    def shared_inputs(self) -> tuple:
        """``(sensor positions left, right, negative tolerance, force limit, min load, out)``:
        what ``sensing_kernels.zmp_estimate`` takes besides the forces and rotations, ``out`` the
        shared measurement's buffer; for a caller that runs it inside its own kernel and then
        calls `shared_measurement` with its code."""
        return (self._pos_l, self._pos_r, self.negative_tolerance, self._limit, self.min_load,
                self._shared_buf)

    def shared_measurement(self, code: int) -> ZmpMeasurement:
        """The shared measurement of `update_shared` from its buffer, just written by
        ``sensing_kernels.zmp_estimate`` with the (non-negative) ``code`` it returned."""
        m = self._shared
        _, _, wl, _, _, wr, alpha, _, _ = self._shared_buf.tolist()
        _SET_W_LEFT(m, wl)
        _SET_W_RIGHT(m, wr)
        _SET_ALPHA(m, alpha)
        if code != self._shared_code:
            self._shared_code = code
            vl, vr = bool(code & 1), bool(code & 2)
            if vl:
                status = "ok" if vr else "single_support_left"
            else:
                status = "single_support_right" if vr else "no_contact"
            _SET_LEFT_VALID(m, vl)
            _SET_RIGHT_VALID(m, vr)
            _SET_VALID(m, vl or vr)
            _SET_STATUS(m, status)
        return m

    def update(
        self,
        f_left: ArrayLike,
        f_right: ArrayLike,
        R_left: ArrayLike | None = None,
        R_right: ArrayLike | None = None,
    ) -> ZmpMeasurement:
        """Estimate both feet's ZMP and the weighted error from one sample of forces.

        f_left, f_right: (k,) normal forces [N]. R_left, R_right: 3×3 rotation of each sole frame
        in the reference-foot frame (None: identity). Raises `SensorError` on wrong shapes.
        """
        fl = _forces(f_left, self._k_l, "f_left")
        fr = _forces(f_right, self._k_r, "f_right")
        if self.jit and _plain_rotation(R_left) and _plain_rotation(R_right):
            measurement = self._update_compiled(fl, fr, R_left, R_right)
            if measurement is not None:
                return measurement
        rl = _rotation(R_left, "R_left")
        rr = _rotation(R_right, "R_right")
        faults: list[str] = []
        xl, yl, wl, vl = self._foot(fl, self._px_l, self._py_l, "left", faults)
        xr, yr, wr, vr = self._foot(fr, self._px_r, self._py_r, "right", faults)

        if vl and vr:
            alpha = 1.0 / (1.0 + wr / wl)  # = W_L / (W_L + W_R), cannot overflow
            status = "ok"
        elif vl:
            alpha = 1.0
            status = "right_faulted" if faults else "single_support_left"
        elif vr:
            alpha = 0.0
            status = "left_faulted" if faults else "single_support_right"
        else:
            alpha = 0.5
            status = "sensor_fault" if faults else "no_contact"
        ex = ey = 0.0
        if vl:
            dx, dy = _rotate(rl, -xl, -yl)
            ex += alpha * dx
            ey += alpha * dy
        if vr:
            dx, dy = _rotate(rr, -xr, -yr)
            ex += (1.0 - alpha) * dx
            ey += (1.0 - alpha) * dy
        return ZmpMeasurement(
            _vec2(xl, yl), _vec2(xr, yr), vl, vr, wl, wr, alpha, _vec2(ex, ey),
            vl or vr, status, tuple(faults),
        )


# update_shared writes these fields of its frozen measurement in place (slot descriptors)
_SET_W_LEFT = ZmpMeasurement.w_left.__set__
_SET_W_RIGHT = ZmpMeasurement.w_right.__set__
_SET_ALPHA = ZmpMeasurement.alpha.__set__
_SET_LEFT_VALID = ZmpMeasurement.left_valid.__set__
_SET_RIGHT_VALID = ZmpMeasurement.right_valid.__set__
_SET_VALID = ZmpMeasurement.valid.__set__
_SET_STATUS = ZmpMeasurement.status.__set__


def _readonly(view: np.ndarray) -> np.ndarray:
    """The view, marked read-only (its base stays writeable for the kernel)."""
    view.flags.writeable = False
    return view


def _plain_rotation(R: object) -> bool:
    """True for a float64 (3, 3) ndarray (what the compiled path takes as it is)."""
    return type(R) is np.ndarray and R.shape == (3, 3) and R.dtype == _F64


def _rotate(r: tuple[float, float, float, float] | None, x: float, y: float) -> tuple[float, float]:
    """Apply a 2×2 block (r00, r01, r10, r11) (None: identity) to (x, y)."""
    if r is None:
        return x, y
    return r[0] * x + r[1] * y, r[2] * x + r[3] * y


def _vec2(x: float, y: float) -> np.ndarray:
    """A read-only (2,) array; the shared zero vector for (0, 0)."""
    if x == 0.0 and y == 0.0:
        return _ZERO2
    v = np.array((x, y))
    v.flags.writeable = False
    return v

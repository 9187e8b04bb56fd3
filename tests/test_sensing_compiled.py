"""The compiled sensing kernels (``wbc.sensing.compiled``) against their NumPy and Python
references: the same lags and the same filter states, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from wbc import kernels
from wbc.sensing import compiled as sensing_kernels
from wbc.sensing.faultlog import FaultLog
from wbc.sensing.latency import LatencyMonitor
from wbc.sensing.limit_cycle import LimitCycleMonitor

pytestmark = pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba is not installed")

N = 6


class _Zmp:
    def __init__(self, left, right, w_left, w_right, left_valid=True, right_valid=True):
        self.zmp_left, self.zmp_right = np.array(left, dtype=float), np.array(right, dtype=float)
        self.w_left, self.w_right = w_left, w_right
        self.left_valid, self.right_valid = left_valid, right_valid


def _latency_pair(expected: int, depth: int = 8) -> tuple[LatencyMonitor, LatencyMonitor]:
    return tuple(LatencyMonitor(N, log=FaultLog(), depth=depth, expected=expected, jit=j)
                 for j in (False, True))


@pytest.mark.parametrize("delay", [0, 1, 2, 5, 30])
def test_echo_lag_matches_numpy(delay: int) -> None:
    rng = np.random.default_rng(delay)
    mons = _latency_pair(min(delay, 3), depth=8)
    sent: list[np.ndarray] = []
    for k in range(300):
        q = rng.normal(size=N) if k % 7 else np.zeros(N)  # repeated commands too
        echo = sent[-1 - delay] + rng.normal(scale=1e-9, size=N) if len(sent) > delay else None
        if k % 11 == 3 and echo is not None:
            echo = echo.copy()
            echo[k % N] = np.nan if k % 2 else np.inf
        lags = [m.update(0.001 * k, echo) for m in mons]
        assert lags[0] == lags[1]
        assert mons[0].worst == mons[1].worst and mons[0]._late == mons[1]._late
        for m in mons:
            m.sent(q)
        sent.append(q)
    assert [e.to_dict() for e in mons[0].log.events] == [e.to_dict() for e in mons[1].log.events]


def test_echo_lag_exact_infinities_match_newest() -> None:
    mons = _latency_pair(0)
    q = np.array([np.inf, 0.0, 1.0, 2.0, 3.0, 4.0])
    for m in mons:
        m.sent(q)
        for _ in range(LatencyMonitor.EVERY - 1):
            m.update(0.0, q)
    assert [m.update(0.0, q.copy()) for m in mons] == [0, 0]


def test_limit_cycle_kernel_matches_python() -> None:
    rng = np.random.default_rng(3)
    weight = 86.5
    mons = [LimitCycleMonitor(weight, 0.001, log=FaultLog(), jit=j) for j in (False, True)]
    for k in range(4000):
        t = 0.001 * k
        rock = 0.004 * np.sin(2 * np.pi * 25 * t) if 1000 < k < 2500 else 0.0
        x = [rock + rng.normal(scale=1e-4), rng.normal(scale=1e-4)]
        wl = 0.5 * weight + 20 * rock / 0.004 + (0.0 if k % 97 else -40.0)
        if k % 53 == 0:
            x[0] = np.nan
        zmp = _Zmp(x, [-x[0], x[1]], wl, weight - wl, left_valid=k % 301 != 0)
        for m in mons:
            m.watch_loads = k < 3500
        assert mons[0].update(t, zmp) == mons[1].update(t, zmp)
        assert mons[0]._ms == mons[1]._ms.tolist()
        np.testing.assert_array_equal(np.array(mons[0]._slow), mons[1]._slow)
    assert mons[0].log.to_list() == mons[1].log.to_list()
    assert any(e["kind"] == "limit_cycle" for e in mons[0].log.to_list())


def _force_readings(k: int, rng: np.random.Generator, weight: float) -> tuple[dict, float | None]:
    """Sole readings with each kind of fault in turn, and the left load share the CoM predicts."""
    share = 0.5 + (0.25 * np.sin(2 * np.pi * k / 900) if 600 < k < 2300 else 0.0)
    if 2300 <= k < 3100:
        share = 0.8
    left = np.full(4, share * weight / 4) + rng.normal(scale=0.2, size=4)
    right = np.full(4, (1 - share) * weight / 4) + rng.normal(scale=0.2, size=4)
    if 300 < k < 500:  # an unloaded channel's noise around 0 N (below it too)
        right[2] = rng.normal(scale=0.5)
    if 1000 < k < 1300:  # stuck
        left[1] = 7.25
    if 1500 < k < 1900:  # zeroed while loaded, the total low
        right[0] = 0.0
        right[1:] *= 0.6
    if k in (2100, 2101, 2350):
        left[3] = np.nan if k != 2350 else np.inf
    if 2500 < k < 3000:  # swapped
        left, right = right, left
    if 3300 < k < 3600:  # too heavy
        left *= 1.4
        right *= 1.4
    if 3700 < k < 3750:  # in the air: the same zeros every tick
        left[:] = 0.0
        right[:] = 0.0
    alpha_kin = None if k % 97 == 5 else share
    return {"left": left, "right": right}, alpha_kin


def test_force_quiet_matches_python(monkeypatch: pytest.MonkeyPatch) -> None:
    from wbc.sensing import plausibility
    from wbc.sensing.plausibility import ForcePlausibility

    quiet = []
    kernel = plausibility.force_quiet
    monkeypatch.setattr(plausibility, "force_quiet", lambda *a: quiet.append(kernel(*a)) or quiet[-1])
    rng = np.random.default_rng(5)
    weight = 86.5
    checks = [ForcePlausibility(weight, log=FaultLog(), jit=j) for j in (False, True)]
    for k in range(4500):
        t = 0.001 * k
        forces, alpha_kin = _force_readings(k, rng, weight)
        if k == 4000:
            forces = None
        elif k == 4001:
            forces = {side: v.astype(np.float32) for side, v in forces.items()}
        upright = not 4100 < k < 4200
        outs = [c.update(t, forces, alpha_kin, upright=upright) for c in checks]
        assert (outs[0] is None) == (outs[1] is None)
        assert (outs[0] is forces) == (outs[1] is forces)
        if outs[0] is not None:
            for side in ("left", "right"):
                np.testing.assert_array_equal(outs[0][side], outs[1][side])
        a, b = checks
        assert a.dropped == b.dropped
        assert (a.total_lp, a.alpha_lp, a.alpha_kin_lp) == (b.total_lp, b.alpha_lp, b.alpha_kin_lp)
        assert (a._low, a._high, a._swap, a._total_ok, a._swap_ok, a._runs) == (
            b._low, b._high, b._swap, b._total_ok, b._swap_ok, b._runs)
        np.testing.assert_array_equal(a._prev, b._prev)  # NaN where a NaN was read
        assert (a._run, a._others, a._zero_run, a._good) == (b._run, b._others, b._zero_run, b._good)
    events = checks[0].log.to_list()
    assert events == checks[1].log.to_list()
    kinds = {e["kind"] for e in events}
    assert {"force_stuck", "force_zero", "force_invalid", "feet_swapped", "force_total_high"} <= kinds
    assert quiet.count(1) > 500 and quiet.count(2) > 50 and quiet.count(0) > 100


def test_imu_up_matches_python() -> None:
    from wbc.controller.safety import FallDetector
    from wbc.model.robot import load_robot

    robot = load_robot("hoap3")
    rng = np.random.default_rng(11)
    falls = [FallDetector(robot, 0.001, jit=j) for j in (False, True)]
    for f in falls:
        f.reset(np.array([0.3, -0.2, 9.7]))
    for k in range(3000):
        gyro = rng.normal(scale=0.5 if k < 2000 else 40.0, size=3)
        accel = np.array([0.0, 0.0, 9.81]) + rng.normal(scale=1.0 if k % 7 else 4.0, size=3)
        if k % 31 == 0:
            gyro[k % 3] = np.nan
        if k % 37 == 0:
            accel[k % 3] = np.inf
        if k % 101 == 0:
            accel[:] = 0.0
        for f in falls:
            f._update_up(gyro, accel)
        assert falls[0].up == falls[1].up
    falls[1]._update_up(None, accel)  # no gyro: the Python path
    falls[0]._update_up(None, accel)
    assert falls[0].up == falls[1].up


@pytest.mark.parametrize("bad", [None, np.nan, np.inf, -np.inf, 1e300, 1.7e308, -1e299])
def test_copy_finite_matches_numpy(bad: float | None) -> None:
    from wbc.sensing.compiled import copy_finite

    src = np.linspace(-2.0, 2.0, 28)
    if bad is not None:
        src[5] = bad
        src[20] = bad
    dst = np.zeros(28)
    copied = copy_finite(src, dst)
    with np.errstate(over="ignore"):
        finite = np.isfinite(src.sum())
    if copied < 0:  # undecided: only for huge finite values, and nothing copied
        assert np.all(np.isfinite(src)) and np.max(np.abs(src)) >= 1e300 and not dst.any()
    else:
        assert bool(copied) == finite
        np.testing.assert_array_equal(dst, src if finite else np.zeros(28))


def test_support_check_matches_the_separate_kernels_bit_for_bit() -> None:
    """`support_check` against `reference_frame` + `fall_geometry` + `polygon_outside`."""
    from wbc.controller.safety import _edges, support_polygon
    from wbc.model.compiled import reference_frame
    from wbc.sensing.compiled import support_check

    def rot(rng):
        q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        return np.asfortranarray(q * np.sign(np.linalg.det(q)))

    rng = np.random.default_rng(8)
    corners = np.array([[0.05, 0.03], [0.05, -0.03], [-0.05, -0.03], [-0.05, 0.03]])
    seen = set()
    for k in range(400):
        R_f, R_ref = rot(rng), rot(rng) if k % 3 else np.eye(3)
        R_l = np.eye(3) + 0.05 * rng.standard_normal((3, 3)) * (k % 2)
        R_r = np.eye(3) + 0.05 * rng.standard_normal((3, 3))
        p_l, p_r = np.array([0.0, 0.0, 0.0]), np.array([0.0, -0.1, 0.01 * rng.standard_normal()])
        com = np.array([0.01, -0.05, 0.25]) + 0.05 * rng.standard_normal(3)
        u = rng.standard_normal(3) * 0.2 + np.array([0.0, 0.0, 1.0])
        u /= np.linalg.norm(u)
        hull = support_polygon(np.vstack([corners + p_l[:2], corners + p_r[:2]]))
        edges = _edges(hull) if k % 5 else np.zeros((0, 5))
        key = (bool(k % 2), bool(k % 3)) if k % 7 else (True, True)
        rotate = bool(k % 4)
        R_ref_frame, p, J = np.empty((3, 3)), np.empty(3), np.empty((6, 1))
        if rotate:
            reference_frame(np.zeros((6, 7)), np.zeros(1), np.zeros(1), R_f, np.zeros(3), R_ref,
                            np.zeros(3), R_ref_frame, p, J)
        else:
            R_ref_frame[:] = R_f
        _, _, g2, x, y, left, right = sensing_kernels.fall_geometry(
            R_ref_frame, *u, com, R_l, p_l, R_r, p_r, corners, 0.02)
        R = np.empty((3, 3))
        code, x2, y2, l2, r2, outside = support_check(
            R, rotate, R_f, R_ref, *u, com, R_l, p_l, R_r, p_r, corners, 0.02, edges, *key)
        np.testing.assert_array_equal(R, R_ref_frame)
        if not g2 > 0.2:
            assert code == 0
            continue
        assert (x2, y2, l2, r2) == (x, y, left, right)
        down = (left, right) if (left or right) else (True, True)
        if edges.shape[0] and down == key:
            assert code == 2 and outside == sensing_kernels.polygon_outside(edges, x, y)
        else:
            assert code == 1
        seen.add(code)
    assert seen == {1, 2}

"""The run loop's compiled arithmetic (`wbc.scenarios.compiled`) against its NumPy reference,
bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc import kernels
from wbc.model import load_robot
from wbc.scenarios import Push, runner
from wbc.scenarios.compiled import (
    PAIRWISE_FROM,
    REC_COLUMNS,
    norm_mode,
    positive_sum,
    record_tick,
    record_tick_shared,
    shared_zmp_buffer,
)
from wbc.scenarios.runner import _load, run_scenario
from wbc.scenarios.scenario import Scenario

pytestmark = pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba not installed")


def test_positive_sum_matches_numpy_bit_for_bit() -> None:
    rng = np.random.default_rng(5)
    for n in range(PAIRWISE_FROM):
        for scale in (1e-3, 1.0, 40.0, 1e6):
            for _ in range(500):
                f = rng.standard_normal(n) * scale + 0.3 * scale
                ref = float(np.maximum(f, 0.0).sum())
                assert positive_sum(f) == ref and math.copysign(1, positive_sum(f)) == \
                    math.copysign(1, ref)
    for special in ([-0.0] * 4, [1.0, math.nan, 2.0, -1.0], [math.inf, -math.inf, 1.0, 0.0]):
        f = np.array(special)
        ref = float(np.maximum(f, 0.0).sum())
        out = positive_sum(f)
        assert (out == ref or (math.isnan(out) and math.isnan(ref)))
        assert math.copysign(1, out) == math.copysign(1, ref)


def test_load_takes_the_reference_where_the_kernel_differs() -> None:
    f = np.random.default_rng(1).standard_normal(3 * PAIRWISE_FROM) + 0.5
    assert _load(f, jit=True) == float(np.maximum(f, 0.0).sum())
    assert _load([1.0, -2.0, 3.0], jit=True) == 4.0
    assert math.isnan(_load(None, jit=True))
    f4 = np.array([1.5, -0.5, 2.25, 0.125])
    assert _load(f4, jit=True) == _load(f4) == 3.875


def _reference_record(row, t, tick, ctrl, q_ref, cmd, tol, com_e, feet_e, zmp):
    """The runner's NumPy path of one tick's record (what `record_tick` must equal)."""
    lower, upper, max_step, q_prev = cmd
    finite = bool(np.all(np.isfinite(q_ref)))
    bad = bool(np.any(q_ref < lower - tol) or np.any(q_ref > upper + tol)
               or np.any(np.abs(q_ref - q_prev) > max_step + tol))
    q_prev[:] = q_ref
    row[0], row[1], row[2] = t, tick, ctrl
    row[3] = ce = math.sqrt(com_e.dot(com_e))
    row[4] = fp = math.sqrt(feet_e[:3].dot(feet_e[:3]))
    row[5] = fo = math.sqrt(feet_e[3:].dot(feet_e[3:]))
    if zmp is not None:
        ze, zl, zr, valid, lv, rv = zmp
        zl = zl if lv else (math.nan, math.nan)
        zr = zr if rv else (math.nan, math.nan)
        row[6], row[7], row[8] = ze[0], ze[1], float(valid)
        row[9], row[10], row[11], row[12] = zl[0], zl[1], zr[0], zr[1]
    return finite, bad, ce, fp, fo


def test_record_tick_matches_the_numpy_path_bit_for_bit() -> None:
    fused = norm_mode()
    assert fused is not None  # this machine's BLAS: one of the two summations
    rng = np.random.default_rng(3)
    n = 6
    lower, upper = -np.ones(n), np.ones(n)
    step = np.full(n, 0.01)
    cmd_a = np.vstack([lower, upper, step, np.zeros(n)])
    cmd_b = cmd_a.copy()
    rec_a = np.full((200, len(REC_COLUMNS)), np.nan)
    rec_b = rec_a.copy()
    nan2 = np.full(2, np.nan)
    for k in range(200):
        scale = 10.0 ** rng.integers(-6, 3)
        q = cmd_a[3] + rng.standard_normal(n) * 0.006
        if k % 17 == 5:
            q[2] = math.nan
        if k % 13 == 7:
            q[1] = 1.5
        com_e, feet_e = rng.standard_normal(3) * scale, rng.standard_normal(6) * scale
        flags = rng.integers(0, 2, 3).astype(bool)
        zmp = None if k % 11 == 0 else (rng.standard_normal(3), rng.standard_normal(2),
                                        rng.standard_normal(2), *flags)
        ref = _reference_record(rec_b[k], 0.001 * k, 3.5, 2.5, q, cmd_b, 1e-12, com_e, feet_e, zmp)
        z = (True, *zmp) if zmp is not None else (False, nan2, nan2, nan2, False, False, False)
        out = record_tick(rec_a, k, 0.001 * k, 3.5, 2.5, q, cmd_a, 1e-12, com_e, feet_e, *z, fused)
        assert out == ref
        np.testing.assert_array_equal(cmd_a, cmd_b)
    np.testing.assert_array_equal(rec_a, rec_b)


def test_record_tick_shared_is_record_tick_on_the_shared_measurement() -> None:
    from wbc.sensing.zmp import ZmpEstimator

    robot = load_robot("hoap3")
    est = ZmpEstimator(robot.feet["left"].sensor_xy, robot.feet["right"].sensor_xy)
    rng = np.random.default_rng(4)
    n = robot.n
    cmd_a = np.vstack([-np.ones(n), np.ones(n), np.full(n, 0.01), np.zeros(n), np.zeros(n)])
    cmd_a[4, :2] = 1e-12, bool(norm_mode())
    cmd_b = cmd_a.copy()
    rec_a = np.full((100, len(REC_COLUMNS)), np.nan)
    rec_b = rec_a.copy()
    R = np.eye(3)
    for k in range(100):
        f = np.abs(rng.standard_normal(8)) * (0.0 if k % 9 == 4 else 20.0)
        if k % 7 == 3:
            f[:4] = 0.0  # the left foot unloaded
        zmp = est.update_shared(f[:4], f[4:], R, R)
        buf = shared_zmp_buffer(zmp)
        assert buf is not None
        q = cmd_a[3] + rng.standard_normal(n) * 0.006
        com_e, feet_e = rng.standard_normal(3), rng.standard_normal(6)
        out = record_tick_shared(rec_a, k, 0.001 * k, 3.5, 2.5, q, cmd_a, com_e, feet_e, buf,
                                 zmp.valid + 2 * zmp.left_valid + 4 * zmp.right_valid)
        ref = record_tick(rec_b, k, 0.001 * k, 3.5, 2.5, q, cmd_b, 1e-12, com_e, feet_e, True,
                          zmp.error, zmp.zmp_left, zmp.zmp_right, zmp.valid, zmp.left_valid,
                          zmp.right_valid, bool(norm_mode()))
        assert out == ref
    np.testing.assert_array_equal(rec_a, rec_b)
    np.testing.assert_array_equal(cmd_a[:4], cmd_b[:4])
    assert shared_zmp_buffer(est.update(f[:4], f[4:], R, R)) is not None  # a copy, same layout
    assert shared_zmp_buffer(est.update(f[:4], f[4:])) is None  # separate arrays


def test_the_compiled_record_gives_the_run_of_the_numpy_record(monkeypatch) -> None:
    sc = Scenario("stand", duration=0.6, faults=[])
    fast, slow = {}, {}
    a = run_scenario(sc, None, progress=False, figures=False, series=fast)
    monkeypatch.setattr(runner, "norm_mode", lambda: None)
    b = run_scenario(sc, None, progress=False, figures=False, series=slow)
    keep = [i for i, c in enumerate(fast["log"].columns) if c not in ("tick_us", "overrun")]
    np.testing.assert_array_equal(fast["log"].data[:, keep], slow["log"].data[:, keep])
    np.testing.assert_array_equal(fast["zmp_err"], slow["zmp_err"])
    for key in ("com_err_rms_m", "feet_pos_err_max_m", "zmp_err_rms_m", "nan_commands",
                "limit_violations", "oscillating", "zmp_std_last_s_m", "lift_off"):
        assert a[key] == b[key]


def test_the_compiled_log_row_is_the_python_row(monkeypatch) -> None:
    sc = Scenario("stand", duration=0.6, push=Push(force=12.0, at=0.2, duration=0.1))
    fast, slow = {}, {}
    rows = []
    kernel = runner.log_row
    monkeypatch.setattr(runner, "log_row", lambda *a: rows.append(kernel(*a)))
    run_scenario(sc, None, progress=False, figures=False, series=fast)
    assert len(rows) == fast["log"].n  # every row compiled
    monkeypatch.setattr(runner, "_small", lambda f: False)  # the row in Python
    run_scenario(sc, None, progress=False, figures=False, series=slow)
    keep = [i for i, c in enumerate(fast["log"].columns) if c not in ("tick_us", "overrun")]
    np.testing.assert_array_equal(fast["log"].data[:, keep], slow["log"].data[:, keep])

"""The run's honest measures on synthetic logs with known answers (rocking, quiet, per-foot
recovery, lift-off, targets), and once in closed loop: a delayed command makes the stand rock."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.scenarios import Scenario, run_scenario
from wbc.scenarios import metrics as m
from wbc.scenarios.runner import _metrics_summary, _survived
from wbc.sim.faults import parse_fault

DT = 0.001
WEIGHT = 8.8024 * m.GRAVITY


def _log(seconds: float = 3.0):
    t = np.arange(round(seconds / DT)) * DT
    zero = np.zeros((t.size, 2))
    half = np.full(t.size, WEIGHT / 2)
    return t, zero.copy(), zero.copy(), half.copy(), half.copy()


def _base_summary(**kw) -> dict:
    base = {"fell": False, "safe_state": None, "feet_pos_err_max_m": 2e-4,
            "feet_ori_err_max_rad": 1e-3, "com_err_rms_m": 1e-3}
    base.update(kw)
    return base


def test_rocking_log_oscillates_and_does_not_survive():
    t, zl, zr, wl, wr = _log()
    s = np.sin(2 * math.pi * 3.0 * t)
    zl[:, 0] = zr[:, 0] = 0.02 * s  # ±20 mm at 3 Hz
    wl += 0.3 * WEIGHT * s
    wr -= 0.3 * WEIGHT * s
    osc = m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT)
    assert osc.oscillating
    assert osc.zmp_std_left[0] == pytest.approx(0.02 / math.sqrt(2), rel=0.01)
    assert osc.load_ptp == pytest.approx(1.2 * WEIGHT, rel=0.01)
    assert osc.window_s == pytest.approx(1.0)
    out = _metrics_summary(Scenario(), _base_summary(), t, DT, np.hstack([zl, zr]),
                           np.column_stack([wl, wr]), WEIGHT)
    summary = _base_summary(**out)
    assert summary["oscillating"] and not _survived(summary)
    assert summary["zmp_std_last_s_m"]["right"][0] == pytest.approx(0.02 / math.sqrt(2), rel=0.01)


def test_each_criterion_alone_flags_a_limit_cycle():
    t, zl, zr, wl, wr = _log()
    zr[:, 1] = np.where(t > 2.0, 0.005 * np.sin(2 * math.pi * 2 * t), 0.0)  # y only, right only
    assert m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT).oscillating
    t, zl, zr, wl, wr = _log()
    swing = 0.11 * WEIGHT * np.sin(2 * math.pi * 1.5 * t)  # W_l − W_r swings by 0.22 W peak to peak
    wl += swing / 2
    wr -= swing / 2
    assert m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT).load_ptp == pytest.approx(0.22 * WEIGHT, rel=0.01)
    assert m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT).oscillating
    wl -= swing / 4  # now 0.11 W peak to peak: under the threshold
    wr += swing / 4
    assert not m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT).oscillating


def test_a_rocking_that_stopped_before_the_last_second_is_not_oscillating():
    t, zl, zr, wl, wr = _log()
    zl[:, 0] = np.where(t < 1.9, 0.02 * np.sin(2 * math.pi * 3 * t), 0.0)
    assert not m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT).oscillating


def test_a_decaying_transient_is_not_a_limit_cycle_a_growing_one_is():
    t, zl, zr, wl, wr = _log()
    s = np.sin(2 * math.pi * 3 * t)
    zl[:, 0] = 0.02 * np.exp(-(t - 2.0).clip(0) / 0.2) * s  # dies with tau 0.2 s in the window
    osc = m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT)
    assert osc.zmp_std_left[0] > m.OSCILLATION_ZMP_STD and not osc.oscillating
    zl[:, 0] = 0.01 * np.exp((t - 3.0) / 0.35) * s  # grows: 0.6 mm at 2 s, 10 mm at the end
    assert m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT).oscillating


def test_a_drift_or_a_weight_shift_is_no_oscillation():
    t, zl, zr, wl, wr = _log()
    u = np.clip(t - 2.0, 0.0, 1.0)
    shift = 0.5 * WEIGHT * u * u * (3 - 2 * u)  # a 1 s smoothstep weight shift in the window
    osc = m.oscillation(t, zl, zr, wl + shift / 2, wr - shift / 2, WEIGHT, DT)
    assert osc.load_ptp == pytest.approx(0.5 * WEIGHT, rel=0.01) and not osc.oscillating
    zl[:, 0] = zr[:, 0] = np.clip(0.015 - 0.03 * (t - 2.0), -0.015, 0.015)  # a drift, 30 mm in 1 s
    osc = m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT)
    assert osc.zmp_std_left[0] > 2 * m.OSCILLATION_ZMP_STD and not osc.oscillating
    zl[:, 0] += 0.01 * np.sin(2 * math.pi * 2.5 * t)  # the same with a 2.5 Hz swing on top
    assert m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT).oscillating


def test_the_window_starts_after_a_push_and_a_short_one_is_not_judged():
    t, zl, zr, wl, wr = _log()
    zl[:, 0] = np.where((t >= 2.0) & (t < 2.3), 0.02 * np.sin(2 * math.pi * 10 * t), 0.0)
    assert m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT).oscillating is False  # dies in the window
    zl[:, 0] = np.where(t >= 2.0, 0.02 * np.sin(2 * math.pi * 3 * t), 0.0)
    osc = m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT, start=2.6)  # 0.4 s left: not judged
    assert not osc.oscillating and osc.window_s == pytest.approx(0.4, abs=DT)
    osc = m.oscillation(t, zl, zr, wl, wr, WEIGHT, DT, start=2.2)
    assert osc.oscillating and osc.window_s == pytest.approx(0.8, abs=DT)


def test_quiet_log_is_not_oscillating_and_survives():
    rng = np.random.default_rng(0)
    t, zl, zr, wl, wr = _log()
    zl += rng.normal(0.0, 2e-4, zl.shape)
    zr += rng.normal(0.0, 2e-4, zr.shape)
    wl += rng.normal(0.0, 0.3, wl.shape)
    wr += rng.normal(0.0, 0.3, wr.shape)
    zl[::7] = np.nan  # invalid samples are left out
    out = _metrics_summary(Scenario(), _base_summary(), t, DT, np.hstack([zl, zr]),
                           np.column_stack([wl, wr]), WEIGHT)
    summary = _base_summary(**out)
    assert not summary["oscillating"] and _survived(summary)
    assert summary["zmp_std_last_s_m"]["left"][0] == pytest.approx(2e-4, rel=0.1)
    assert summary["targets_met"]
    assert summary["lift_off"] == {"left": {"total_s": 0.0, "longest_s": 0.0},
                                   "right": {"total_s": 0.0, "longest_s": 0.0}}


def _pushed(back_left: float | None, back_right: float | None, seconds: float = 3.0):
    """ZMPs 2 cm out from the push (1.0 s) until each foot's return time (None: never)."""
    t, zl, zr, _, _ = _log(seconds)
    for z, back in ((zl, back_left), (zr, back_right)):
        z[(t >= 1.0) & (t < (math.inf if back is None else back)), 0] = 0.02
        z[(t >= 1.0) & (t < (math.inf if back is None else back)) & (t < 1.05), 1] = -0.03
    return t, zl, zr


def test_recovery_needs_both_feet():
    t, zl, zr = _pushed(1.3, None)
    assert m.zmp_recovery_time(t, zl, zr, 1.0, DT) is None
    t, zl, zr = _pushed(None, 1.3)
    assert m.zmp_recovery_time(t, zl, zr, 1.0, DT) is None


def test_recovery_of_both_feet_is_timed_to_a_tick():
    t, zl, zr = _pushed(1.3, 1.3)
    assert m.zmp_recovery_time(t, zl, zr, 1.0, DT) == pytest.approx(0.3, abs=DT / 2)
    t, zl, zr = _pushed(1.15, 1.3)
    assert m.zmp_recovery_time(t, zl, zr, 1.0, DT) == pytest.approx(0.3, abs=DT / 2)
    t, zl, zr = _pushed(1.0, 1.0)
    assert m.zmp_recovery_time(t, zl, zr, 1.0, DT) == 0.0


def test_no_recovery_when_the_run_ends_out_or_returns_at_its_very_end():
    t, zl, zr = _pushed(None, None)
    assert m.zmp_recovery_time(t, zl, zr, 1.0, DT) is None
    t, zl, zr = _pushed(2.9, 2.9)  # back 0.1 s before the end: not shown to last
    assert m.zmp_recovery_time(t, zl, zr, 1.0, DT) is None
    t, zl, zr = _pushed(2.75, 2.75)  # back 0.25 s before the end: a recovery
    assert m.zmp_recovery_time(t, zl, zr, 1.0, DT) == pytest.approx(1.75, abs=DT / 2)


def test_an_unloaded_foot_is_not_back():
    t, zl, zr = _pushed(1.3, 1.3)
    zl[(t >= 1.0) & (t < 1.6)] = np.nan  # the left foot's ZMP not valid (lifted) until 1.6 s
    assert m.zmp_recovery_time(t, zl, zr, 1.0, DT) == pytest.approx(0.6, abs=DT / 2)


def test_lift_off_total_and_longest():
    t, _, _, wl, wr = _log()
    wl[(t >= 1.0) & (t < 1.2)] = 0.01 * WEIGHT
    wl[(t >= 2.0) & (t < 2.05)] = 0.0
    wl[(t >= 2.5) & (t < 2.6)] = 0.06 * WEIGHT  # light but above the threshold
    lo = m.lift_off(wl, WEIGHT, DT)
    assert lo.total_s == pytest.approx(0.25, abs=DT / 2)
    assert lo.longest_s == pytest.approx(0.2, abs=DT / 2)
    assert m.lift_off(wr, WEIGHT, DT) == (0.0, 0.0)
    assert m.lift_off(wl, WEIGHT, DT, expected=t < 1.1).total_s == pytest.approx(0.1, abs=DT / 2)


def test_targets_flag_a_side_push_that_lifts_the_feet():
    targets = m.tracking_targets(0.0149, 0.078, 0.0018)  # the 40 N side push's errors
    assert not targets["feet_pos_err_max_m"]["met"] and not targets["feet_ori_err_max_rad"]["met"]
    assert targets["com_err_rms_m"]["met"]
    assert all(v["met"] for v in m.tracking_targets(5e-4, 5e-3, 4e-3).values())
    assert not m.tracking_targets(5e-4, 5e-3, 6e-3)["com_err_rms_m"]["met"]
    assert not m.tracking_targets(float("nan"), 0.0, 0.0)["feet_pos_err_max_m"]["met"]


@pytest.mark.parametrize("delayed", [True, False])
def test_closed_loop_delay_makes_the_stand_rock(delayed):
    """Known (docs/balance.md): on the ideal plant, a 1-tick command delay makes the previous
    damping gains (kv 0.8 s behind a 20 Hz derivative) rock, with no checks to fade them."""
    faults = [parse_fault("control_delay@0.2:value=1")] if delayed else []
    s = run_scenario(Scenario(duration=3.0, faults=faults, plant="ideal",
                              zmp_gains={"kv": 0.8, "velocity_cutoff_hz": 20.0}),
                     progress=False, checks=False, figures=False)
    assert not s["fell"]
    assert s["oscillating"] is delayed
    assert s["survived"] is not delayed

"""Run a scenario: the controller in closed loop with the simulated robot, logged and measured."""

from __future__ import annotations

import json
import math
import time
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from wbc import kernels
from wbc.controller import compiled as controller_kernels
from wbc.controller.safety import SafetySupervisor
from wbc.scenarios import metrics
from wbc.scenarios.compiled import (
    LOG_ROW_COLS,
    PAIRWISE_FROM,
    REC_COLUMNS,
    log_row,
    norm_mode,
    positive_sum,
    record_tick,
    record_tick_shared,
    shared_zmp_buffer,
)
from wbc.scenarios.kind import ScenarioKind
from wbc.scenarios.log import RunLog
from wbc.scenarios.loop import build_loop
from wbc.scenarios.progress import Progress, announce_compile
from wbc.scenarios.registry import scenario_kind
from wbc.scenarios.scenario import Scenario

#: the weighted ZMP error must stay below this after a push for the robot to have "recovered"
#: (``zmp_recovery_weighted_s``; ``zmp_recovery_time_s`` judges each foot, `metrics`)
ZMP_RECOVERY_BAND = 0.01
_PROGRESS_EVERY = 50  # ticks between progress-line updates
_F8 = np.dtype(np.float64)
_REC = {c: i for i, c in enumerate(REC_COLUMNS)}
_NAN2 = np.full(2, np.nan)  # `record_tick`'s ZMP arguments when there is no measurement


def _columns(joints: tuple[str, ...]) -> list[str]:
    cols = ["time"]
    cols += [f"q_{j}" for j in joints] + [f"qref_{j}" for j in joints]
    cols += ["com_x", "com_y", "com_z", "com_ref_x", "com_ref_y", "com_ref_z"]
    cols += ["com_err", "inj_x", "inj_y", "feet_pos_err", "feet_ori_err"]
    cols += ["zmp_left_x", "zmp_left_y", "zmp_right_x", "zmp_right_y"]
    cols += ["w_left", "w_right", "alpha", "zmp_err_x", "zmp_err_y", "zmp_valid"]
    cols += ["push_x", "push_y", "torso_height", "torso_tilt", "tick_us", "saturated"]
    cols += ["tick_dt_ms", "w_left_raw", "w_right_raw", "left_dropped", "right_dropped",
             "zmp_gate", "faults_active", "imu_tilt", "com_outside", "safe_state", "overrun"]
    return cols


def run_scenario(
    scenario: Scenario,
    out: Path | None = None,
    *,
    progress: bool = True,
    video: Path | None = None,
    checks: bool = True,
    figures: bool = True,
    series: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Simulate ``scenario``; write ``log.csv``, ``summary.json`` and figures to ``out``.

    The controller runs inside a `SafetySupervisor` (input plausibility, fall detection and
    safe state, watchdog); ``checks=False`` turns its plausibility checks off (the raw readings
    go to the controller). ``scenario.faults`` are injected by a `FaultyRobot` around the
    simulation. Returns the summary (see README, "Experiments", for the meaning of each field;
    ``faults`` lists what the controller detected, ``injected_faults`` what was injected).
    ``series``: a dict filled with the per-tick arrays (``time``, ``tick_us``, ``zmp_err``) and
    the `RunLog` (``log``), for longer analyses (the soak test).
    """
    from wbc.sim.mujoco_backend import VideoRecorder

    if progress:  # building the loop runs the first kernels: say it before, not after
        announce_compile()
    loop = build_loop(scenario, checks=checks)
    robot, sim, bot, ctrl, kind = loop.robot, loop.sim, loop.bot, loop.ctrl, loop.kind
    supervisor = loop.supervisor
    plant_profile = loop.plant
    dt = sim.dt
    t_start = loop.t_start
    com_task = ctrl.task("com")
    feet_task = ctrl.task("feet")

    ticks = round(scenario.duration / dt)
    log_every = max(1, round(1.0 / (scenario.log_rate * dt)))
    log = RunLog(_columns(robot.joint_names) + list(kind.log_columns), ticks // log_every + 1)
    kind_columns = bool(kind.log_columns)
    ix = log.index
    n = robot.n
    lower, upper = robot.lower, robot.upper
    max_step = robot.velocity_limit * dt
    rec = np.full((ticks, len(REC_COLUMNS)), np.nan)  # the per-tick record (`REC_COLUMNS`)
    rec[:, _REC["zmp_valid"]] = 0.0
    n_left, n_right = (len(f) for f in sim.true_forces().values())  # pads: left's, then right's
    pads = np.zeros((ticks, n_left + n_right))  # the true load of each pad [N]
    nan_commands = 0
    limit_violations = 0
    fall_time: float | None = None
    safe_until: float | None = None
    q_prev = sim.q_ref  # the command the servos held while settling (a copy)
    bar = Progress(ticks, f"{scenario.kind}", enabled=progress, dt=dt)
    recorder = VideoRecorder(sim, video) if video is not None else None
    forces_check = supervisor.forces
    fall = supervisor.fall
    gate = supervisor.gate
    compiled = kernels.ENABLED
    hooks = loop.hooks
    # the fall test of the tick (the simulation's own, unless the kind has its own)
    fallen = sim.fell if type(kind).fell is ScenarioKind.fell else partial(kind.fell, loop)
    # the log's column indices, looked up once
    c_q, c_qref = 1, 1 + n
    c_com, c_com_ref, c_com_err = ix["com_x"], ix["com_ref_x"], ix["com_err"]
    c_feet_ori, c_zl, c_zvalid = ix["feet_ori_err"], ix["zmp_left_x"], ix["zmp_valid"]
    c_push, c_overrun = ix["push_x"], ix["overrun"]
    # the log's columns from com_err to zmp_valid and from push_x to overrun are consecutive
    # (`_columns`): each run of scalars goes into its row in one assignment
    c_push_end = c_overrun + 1
    com_e, feet_e = com_task.error, feet_task.error  # the tasks' own buffers, updated in place
    feet_p, feet_o = feet_e[:3], feet_e[3:]
    # the record, the norms and the command check in one compiled call per tick
    fused = compiled and com_e.shape == (3,) and feet_e.shape == (6,) and norm_mode() is not None
    fma = bool(norm_mode()) if fused else False
    check_tol = 1e-12
    # `record_tick`'s command-check rows, then `record_tick_shared`'s tolerance and norm mode
    cmd = np.vstack([lower, upper, max_step, q_prev, np.zeros(n)])
    cmd[4, :2] = check_tol, fma
    z_shared, z_buf = None, _NAN2  # the shared ZMP measurement and its buffer, once checked
    nan2 = (math.nan, math.nan)
    # `log_row`'s column starts and the supervisor's state it reads (compiled runs)
    packed, s_at = supervisor.packed_state()
    starts = {"n": n, "q": c_q, "qref": c_qref, "com": c_com, "com_ref": c_com_ref,
              "com_err": c_com_err, "zmp_left": c_zl, "push": c_push, "s_elapsed": s_at["elapsed"],
              "s_tilt": s_at["tilt"], "s_com_outside": s_at["com_outside"]}
    row_cols = np.array([starts[name] for name in LOG_ROW_COLS], dtype=np.int64)
    row_arrays = type(com_task.injection) is np.ndarray and com_task.injection.shape == (3,)
    faults_active = supervisor.faults.active
    perf_ns = time.perf_counter_ns
    hypot, sqrt = math.hypot, math.sqrt
    wall0 = time.perf_counter()
    warmup_s = 0.0
    k = 0
    done = 0
    t = 0.0
    t_end = scenario.duration - 0.5 * dt
    while k < ticks:
        t = sim.time - t_start
        if t > t_end:
            break
        state = bot.read()
        for hook in hooks:
            hook(t)
        c0 = perf_ns()
        q_ref = supervisor.step(state, t, sim.q_ref if checks else None)
        tick = (perf_ns() - c0) * 1e-3
        zmp = ctrl.info.zmp
        if fused and zmp is not None and (zmp is z_shared or _shares(zmp)):
            if zmp is not z_shared:
                z_shared, z_buf = zmp, shared_zmp_buffer(zmp)
            finite, bad, ce, fp, fo = record_tick_shared(
                rec, k, t, tick, supervisor.last_controller_s * 1e6, q_ref, cmd, com_e, feet_e,
                z_buf, zmp.valid + 2 * zmp.left_valid + 4 * zmp.right_valid)
        elif fused:
            if zmp is None:
                finite, bad, ce, fp, fo = record_tick(
                    rec, k, t, tick, supervisor.last_controller_s * 1e6, q_ref, cmd, check_tol, com_e,
                    feet_e, False, _NAN2, _NAN2, _NAN2, False, False, False, fma)
            else:
                finite, bad, ce, fp, fo = record_tick(
                    rec, k, t, tick, supervisor.last_controller_s * 1e6, q_ref, cmd, check_tol, com_e,
                    feet_e, True, zmp.error, zmp.zmp_left, zmp.zmp_right, zmp.valid, zmp.left_valid,
                    zmp.right_valid, fma)
        else:
            r = rec[k]
            r[0], r[1], r[2] = t, tick, supervisor.last_controller_s * 1e6
            q_prev = cmd[3]
            if compiled:  # the same checks, and q_prev[:] = q_ref, in one compiled call
                finite, bad = controller_kernels.command_check(q_ref, q_prev, lower, upper,
                                                               max_step, check_tol)
            else:
                finite = bool(np.all(np.isfinite(q_ref)))
                bad = bool(np.any(q_ref < lower - check_tol) or np.any(q_ref > upper + check_tol)
                           or np.any(np.abs(q_ref - q_prev) > max_step + check_tol))
                q_prev[:] = q_ref
            r[3] = ce = sqrt(com_e.dot(com_e))  # what np.linalg.norm computes, bit for bit
            r[4] = fp = sqrt(feet_p.dot(feet_p))
            r[5] = fo = sqrt(feet_o.dot(feet_o))
            if zmp is not None:
                ze = zmp.error
                zl = zmp.zmp_left if zmp.left_valid else nan2
                zr = zmp.zmp_right if zmp.right_valid else nan2
                r[6], r[7], r[8] = ze[0], ze[1], float(zmp.valid)
                r[9], r[10], r[11], r[12] = zl[0], zl[1], zr[0], zr[1]
        if not finite:
            nan_commands += 1
        if bad:
            limit_violations += 1
        bot.command(q_ref)
        bot.step()
        if recorder is not None:
            recorder.capture()
        sim.pad_loads(pads[k])
        if k % log_every == 0:
            info = ctrl.info
            row = log.row()
            forces = state.forces
            fl, fr = forces.get("left"), forces.get("right")
            if (compiled and _small(fl) and _small(fr) and row_arrays
                    and type(com_task.desired) is np.ndarray):  # the arrays' columns in one call
                push, dropped = sim.pushing(), forces_check.dropped
                row[c_push : c_push_end] = (
                    push[0], push[1], sim.torso_height(), sim.torso_tilt(), tick,
                    float(info.saturated), 0.0, 0.0, 0.0, float(dropped["left"]),
                    float(dropped["right"]), gate.scale if gate is not None else math.nan,
                    len(faults_active), 0.0, 0.0, float(supervisor.safe_state is not None),
                    float(supervisor.last_tick_s > supervisor.watchdog.budget))
                if zmp is None:
                    log_row(row, row_cols, rec, k, state.q, q_ref, ctrl.kin.com(),
                            com_task.desired, com_task.injection, fl, fr, packed, False,
                            math.nan, math.nan, math.nan)
                else:
                    log_row(row, row_cols, rec, k, state.q, q_ref, ctrl.kin.com(),
                            com_task.desired, com_task.injection, fl, fr, packed, True,
                            zmp.w_left, zmp.w_right, zmp.alpha)
            else:
                row[0] = t
                row[c_q : c_q + n] = state.q
                row[c_qref : c_qref + n] = q_ref
                row[c_com : c_com + 3] = ctrl.kin.com()
                row[c_com_ref : c_com_ref + 3] = com_task.desired
                inj = com_task.injection
                row[c_com_err : c_feet_ori + 1] = (ce, inj[0], inj[1], fp, fo)
                if zmp is not None:
                    r = rec[k]
                    row[c_zl : c_zvalid + 1] = (r[9], r[10], r[11], r[12], zmp.w_left, zmp.w_right,
                                                zmp.alpha, r[6], r[7], float(zmp.valid))
                push = sim.pushing()
                forces, dropped = state.forces, forces_check.dropped
                row[c_push : c_push_end] = (
                    push[0], push[1], sim.torso_height(), sim.torso_tilt(), tick,
                    float(info.saturated), 1000.0 * supervisor.elapsed, _load(forces.get("left"), compiled),
                    _load(forces.get("right"), compiled), float(dropped["left"]), float(dropped["right"]),
                    gate.scale if gate is not None else math.nan, len(faults_active), fall.tilt,
                    fall.com_outside, float(supervisor.safe_state is not None),
                    float(supervisor.last_tick_s > supervisor.watchdog.budget))
            if kind_columns:
                kind.log_row(loop, row, ix)
        k += 1
        done = k
        if k == _WARMUP_TICKS:  # the first ticks compile the kernels (numba caches them)
            warmup_s = time.perf_counter() - wall0
            wall0 = time.perf_counter()
            bar.restart_rate(k)
        if k % _PROGRESS_EVERY == 0:
            bar.update(min(round((t + dt) / dt), ticks))
        if fallen():
            fall_time = t
            break
        if supervisor.safe_state is not None:  # `in_safe_state`
            # keep simulating a while to show what the safe state does, then stop
            safe_until = t + SAFE_STATE_WATCH if safe_until is None else safe_until
            if t >= safe_until:
                break
    if done:
        bar.update(min(round((t + dt) / dt), ticks))
    bar.close()
    wall = time.perf_counter() - wall0
    rec = rec[:done]
    times, tick_us, ctrl_us, com_err, feet_pos, feet_ori = (
        np.ascontiguousarray(rec[:, i]) for i in range(6))
    zmp_feet = np.ascontiguousarray(rec[:, _REC["zmp_left_x"]:])
    # the weighted ZMP error's norm (NaN: not valid), as math.hypot gives it
    zmp_err = np.array(list(map(hypot, rec[:, 6].tolist(), rec[:, 7].tolist())), dtype=float)
    zmp_err[rec[:, 8] == 0.0] = math.nan  # the record's flag is 0.0 or 1.0
    # each foot's true load [N]: the sum of its pads, as `MujocoRobot.foot_loads` sums them
    loads = np.stack([pads[:, :n_left].sum(axis=1), pads[:, n_left:].sum(axis=1)], axis=1)
    if recorder is not None:
        recorder.close()
    summary = _summary(
        scenario, done, dt, wall, warmup_s, times, tick_us, zmp_err, com_err,
        feet_pos, feet_ori, nan_commands, limit_violations, fall_time,
        sim.clipped_commands, log,
    )
    summary.update(_safety_summary(supervisor, bot, ctrl_us, tick_us))
    summary["plant"] = _plant_summary(scenario, plant_profile, sim)
    summary.update(_metrics_summary(scenario, summary, times, dt, zmp_feet,
                                    loads[:done], robot.total_mass * metrics.GRAVITY))
    summary["survived"] = _survived(summary)
    if series is not None:
        series.update(log=log, time=times, tick_us=tick_us, zmp_err=zmp_err)
    if out is not None:
        write_outputs(out, log, summary, figures=figures)
    return summary


#: after the supervisor enters its safe state, the run goes on this long [s] and stops
SAFE_STATE_WATCH = 1.0

_WARMUP_TICKS = 10
"""Ticks left out of the real-time factor: the first ones compile numba's kernels on a fresh
install (≈ 10 s, then cached on disk), which says nothing about the loop's speed."""


def _small(f: Any) -> bool:
    """A foot's readings `log_row` sums (as `_load` would with its compiled sum)."""
    return (type(f) is np.ndarray and f.dtype == _F8 and f.ndim == 1
            and f.shape[0] < PAIRWISE_FROM)


def _shares(zmp: Any) -> bool:
    """Whether ``zmp``'s arrays are views of one buffer (`shared_zmp_buffer`)."""
    return shared_zmp_buffer(zmp) is not None


def _survived(summary: dict[str, Any]) -> bool:
    """Not fallen, not stopped by the supervisor (safe state: the task controller gave up, even
    if the robot, holding its last command, still stood when the run ended), and not ending in
    a sustained limit cycle (``oscillating``)."""
    return bool(not summary["fell"] and summary.get("safe_state") is None
                and not summary.get("oscillating", False))


def _metrics_summary(
    sc: Scenario, summary: dict[str, Any], t: np.ndarray, dt: float, zmp_feet: np.ndarray,
    loads: np.ndarray, weight: float,
) -> dict[str, Any]:
    """Limit cycle, per-foot ZMP recovery, tracking targets and lift-off (`metrics`)."""
    zl, zr = zmp_feet[:, 0:2], zmp_feet[:, 2:4]
    start = (sc.push.at + sc.push.duration + metrics.OSCILLATION_AFTER_PUSH
             if sc.push.force > 0 else None)
    osc = metrics.oscillation(t, zl, zr, loads[:, 0], loads[:, 1], weight, dt, start=start)
    kind = scenario_kind(sc.kind)
    targets = kind.targets(sc, summary)
    expected = kind.contact_expected(sc, t)
    out: dict[str, Any] = {
        "oscillating": osc.oscillating,
        "zmp_std_last_s_m": {"left": list(osc.zmp_std_left), "right": list(osc.zmp_std_right)},
        "load_diff_ptp_last_s_n": osc.load_ptp,
        "oscillation_window_s": osc.window_s,
        "targets": targets,
        "targets_met": all(v["met"] for v in targets.values()),
        "lift_off": {
            side: metrics.lift_off(loads[:, i], weight, dt,
                                   None if expected is None else expected[:, i])._asdict()
            for i, side in enumerate(("left", "right"))
        },
    }
    if sc.push.force > 0:
        end = sc.push.at + sc.push.duration
        out["zmp_recovery_time_s"] = (None if summary["fell"] else
                                      metrics.zmp_recovery_time(t, zl, zr, end, dt))
    return out


def _plant_summary(sc: Scenario, profile: Any, sim: Any) -> dict[str, Any]:
    """The applied plant profile as plain numbers, with its name, overrides and seed."""
    out = profile.as_dict()
    out["name"] = sc.plant
    out["overrides"] = [k for k in ("command_delay", "model_error") if getattr(sc, k) is not None]
    out["model_error_seed"] = sim.model_error_seed if profile.model_error > 0 else None
    out["description"] = profile.describe()
    return out


def _load(f: Any, jit: bool = False) -> float:
    """A foot's load in the log row: its readings' positive part summed (NaN: no reading);
    jit: in one compiled call where it is NumPy's sum bit for bit."""
    if f is None:
        return float("nan")
    if jit and type(f) is np.ndarray and f.dtype == _F8 and f.ndim == 1 and (
            f.shape[0] < PAIRWISE_FROM):
        return positive_sum(f)
    return float(np.maximum(f, 0.0).sum())  # what np.clip(f, 0, None) gives, sooner


def _safety_summary(
    supervisor: SafetySupervisor, bot: Any, ctrl_us: np.ndarray, tick_us: np.ndarray
) -> dict[str, Any]:
    sup = supervisor.summary()
    overhead = tick_us - ctrl_us
    return {
        "faults": sup["faults"],
        "fault_kinds": sorted({f["kind"] for f in sup["faults"]}),
        "injected_faults": list(getattr(bot, "injected", [])),
        "safe_state": sup["safe_state"],
        "late_ticks": sup["late_ticks"],
        "watchdog_overruns": sup["watchdog"]["overruns"],
        "watchdog": sup["watchdog"],
        "checks": supervisor.checks,
        "controller_us_median": float(np.median(ctrl_us)) if ctrl_us.size else float("nan"),
        "supervisor_overhead_us_median": float(np.median(overhead)) if overhead.size else float("nan"),
    }


def _rms(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def _max(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.max(x)) if x.size else float("nan")


def _summary(
    sc: Scenario, ticks: int, dt: float, wall: float, warmup_s: float, t: np.ndarray,
    tick_us: np.ndarray,
    zmp_err: np.ndarray,
    com_err: np.ndarray, feet_pos: np.ndarray, feet_ori: np.ndarray, nan_commands: int,
    limit_violations: int, fall_time: float | None, clipped: int, log: RunLog,
) -> dict[str, Any]:
    summary: dict[str, Any] = {
        "scenario": sc.kind,
        "zmp_mode": sc.zmp,
        "duration_s": round(float(t[-1] + dt), 6) if t.size else 0.0,  # to the µs: no 8.000000000000451
        "fell": fall_time is not None,
        "fall_time_s": fall_time,
        "ticks": ticks,
        "nan_commands": nan_commands,
        "limit_violations": limit_violations,
        "clipped_commands": clipped,
        "tick_us_median": float(np.median(tick_us)),
        "tick_us_p99": float(np.percentile(tick_us, 99)),
        # after the first _WARMUP_TICKS ticks (on a fresh install they compile the kernels:
        # ``warmup_s``), over the simulated time that follows them
        "real_time_factor": (float(t[-1] + dt - _WARMUP_TICKS * dt)
                             if t.size > _WARMUP_TICKS else 0.0) / max(wall, 1e-9),
        "warmup_s": warmup_s,
        "com_err_rms_m": _rms(com_err),
        "com_err_max_m": _max(com_err),
        "feet_pos_err_max_m": _max(feet_pos),
        "feet_ori_err_max_rad": _max(feet_ori),
        "zmp_err_rms_m": _rms(zmp_err),
        "zmp_err_max_m": _max(zmp_err),
        "fall_criteria": "torso CoM below 60 % of its start height, or torso tilt > 0.8 rad",
    }
    if sc.push.force > 0:
        end = sc.push.at + sc.push.duration
        after = t >= end
        outside = after & ~(np.nan_to_num(zmp_err, nan=1.0) < ZMP_RECOVERY_BAND)
        if fall_time is not None:
            recovery = None
        elif not np.any(outside):
            recovery = 0.0
        else:
            last = t[np.flatnonzero(outside)[-1]]
            recovery = float(last + dt - end) if last + dt < t[-1] else None
        summary.update(
            push_force_n=sc.push.force,
            push_direction_deg=sc.push.direction,
            push_duration_s=sc.push.duration,
            push_impulse_ns=sc.push.impulse,
            zmp_recovery_weighted_s=recovery,
            zmp_err_peak_after_push_m=_max(zmp_err[t >= sc.push.at]),
        )
    summary.update(scenario_kind(sc.kind).metrics(sc, log))
    summary["settings"] = sc.settings()
    return summary


def write_outputs(out: Path, log: RunLog, summary: dict[str, Any], figures: bool = True) -> None:
    """``log.csv``, ``summary.json`` and (unless ``figures`` is False) the figures into ``out``."""
    from wbc.plots.figures import save_figures

    out.mkdir(parents=True, exist_ok=True)
    log.write_csv(out / "log.csv")
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=_json) + "\n")
    if figures:
        data = log.as_dict()
        save_figures(data, out, title=_title(summary), fall_time=summary.get("fall_time_s"))
        scenario_kind(summary["scenario"]).figures(data, out)


def _json(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def _title(summary: dict[str, Any]) -> str:
    title = f"{summary['scenario']} (ZMP regulation: {summary['zmp_mode']})"
    if "push_force_n" in summary:
        title += (f", push {summary['push_force_n']:g} N × {summary['push_duration_s']:g} s "
                  f"at {summary['push_direction_deg']:g}°")
    return title

"""Sustained forward force from the stack's stiffness, not the ZMP regulator: with
``q_ref = q + Δq`` a task holds its error against an external load with the servo stiffness
only (steady error ≈ τ/k per unit gain). Per candidate (a JSON dict): the largest forward
force held 1.5 s (the bisection of ``stand_pushes.py``: [0, 14] N, 0.1 N), the recovery after
1 N·s forward and its swing past the centre, the standing ZMP RMS, the trunk bend at 7 N, and
with ``--full`` the short pushes in the four directions, the recovery and standing RMS with
noise (checks off) and the 20 s squat. A run the safety supervisor stops early counts as a
fall (``_common.survives`` counts it as survived).

    python experiments/stack_stiffness.py '{}' '{"gain": {"pelvis": 3}}' [--full]

Candidate keys (all optional):

- ``stack``: options of ``build_stack`` (``pelvis_gain`` … within (0, 1]);
- ``gain``: ``{task name: g or [g per row]}`` per-tick gains set on the built stack, allowed > 1 (the
  tasks' gain setter caps them at 1, so they are written past it: prototype only);
- ``move``: ``{task name: priority index}`` (e.g. ``{"pelvis": 1}``: above the CoM);
- ``loop``: ``{task name: {"ki": 1/s, "limit": rad, "kd": s, "cutoff": Hz}}`` an integral
  and/or a damping term on the posture or the pelvis orientation task's error, prototyped
  by moving the task's target before each tick (``_TaskLoop``);
- ``zmp_gains``: the regulator's gains.

Candidates run in parallel (``--jobs``, default 2). Markdown on stdout, JSON in
out/experiments/stack_stiffness[_<label>].json.
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
import pinocchio as pin
from _common import (
    DIRECTIONS,
    NOISE,
    PUSH_AT,
    SHORT,
    Scenario,
    Timer,
    bisect,
    fmt,
    log,
    overshoot,
    run,
    run_logged,
    save,
    stand,
    survives,
    table,
    zmp_rms,
)

import wbc.scenarios.loop as closed_loop
from wbc.controller import build_stack

_EXTRA = ("gain", "move", "loop")


class _TaskLoop:
    """An integral and/or a damping term on a task's error, by moving the task's target
    before each tick: ``offset = ki ∫ε₀ dt + kd dε₀/dt`` (ε₀ the task's error to its original
    target, from the last tick; the integral clamped to ±limit, the rate low-passed at
    ``cutoff`` Hz); the posture's ``desired`` moves by the offset, the pelvis orientation's
    ``R_desired`` by the rotation exp(offset) in the outer frame (its error's axes). The
    solver's input is then ``e = g (ε + offset)``: with ``q_ref = q + Δq`` the damping term
    adds ``g k kd`` of viscous damping (servo stiffness k) to the task's coordinates."""

    def __init__(self, task: Any, dt: float, ki: float = 0.0, limit: float = 0.05,
                 kd: float = 0.0, cutoff: float = 20.0):
        self.task, self.dt = task, dt
        self.ki, self.limit, self.kd = float(ki), float(limit), float(kd)
        self.a = 1.0 - np.exp(-2 * np.pi * cutoff * dt)
        self.I = np.zeros(task.dim)
        self.offset = np.zeros(task.dim)
        self.rate = np.zeros(task.dim)
        self.e_prev: np.ndarray | None = None
        self.d0: np.ndarray | None = None

    def before_tick(self) -> None:
        task = self.task
        frame = hasattr(task, "R_desired")
        target = task.R_desired if frame else task.desired
        if target is None:
            return
        if self.d0 is None:
            self.d0 = target.copy()
        e0 = task.error - self.offset  # small angles for the orientation
        if not np.all(np.isfinite(e0)):  # a tick that did not compute the task (safe state)
            return
        if self.e_prev is not None:
            self.rate += self.a * ((e0 - self.e_prev) / self.dt - self.rate)
        self.e_prev = e0.copy()
        self.I = np.clip(self.I + self.ki * e0 * self.dt, -self.limit, self.limit)
        self.offset = self.I + np.clip(self.kd * self.rate, -self.limit, self.limit)
        if frame:
            task.R_desired = pin.exp3(self.offset) @ self.d0
        else:
            task.desired = self.d0 + self.offset


def _stack(robot: Any, options: dict | None = None, **kw: Any) -> Any:
    """``build_stack`` and the candidate's changes (``gain``, ``move``, ``loop`` in
    ``options``) on the built controller."""
    options = dict(options or {})
    gain, move, loop = options.pop("gain", None), options.pop("move", None), options.pop("loop", None)
    ctrl = build_stack(robot, options, **kw)
    for name, g in (gain or {}).items():
        task = ctrl.task(name)
        task._gain = np.broadcast_to(np.asarray(g, dtype=float), (task.dim,)).copy()  # > 1
    for name, index in (move or {}).items():
        ctrl.move_task(name, int(index), blend_time=0.0)
    if loop:
        loops = [_TaskLoop(ctrl.task(n), ctrl.dt, **spec) for n, spec in loop.items()]
        step = ctrl.step

        def stepped(t: float, q: np.ndarray, forces: Any = None) -> np.ndarray:
            for loop in loops:
                loop.before_tick()
            return step(t, q, forces)

        ctrl.step = stepped
    return ctrl


def _patch() -> None:
    closed_loop.build_stack = _stack  # the closed-loop builder makes its controller with this


def _kw(cand: dict, noise: bool = False) -> dict:
    controller = dict(cand.get("stack", {}))
    for key in _EXTRA:
        if key in cand:
            controller[key] = cand[key]
    return dict(zmp_gains=cand.get("zmp_gains", {}), controller=controller,
                **(NOISE if noise else {}))


def bend(lg: dict, t0: float, t1: float) -> dict[str, float]:
    """Change [mrad] of the torso tilt and the mean hip pitch from before the push to t1."""
    t = lg["time"]
    before, at = np.searchsorted(t, t0 - 0.01), np.searchsorted(t, t1)
    hips = 0.5 * (lg["q_l_hip_pitch"] + lg["q_r_hip_pitch"]) if "q_l_hip_pitch" in lg else None
    out = {"tilt_mrad": 1e3 * float(lg["torso_tilt"][at] - lg["torso_tilt"][before])}
    if hips is not None:
        out["hip_pitch_mrad"] = 1e3 * float(hips[at] - hips[before])
    out["com_x_mm"] = 1e3 * float(lg["com_x"][at] - lg["com_x"][before])
    return out


def _swing(summary: dict, lg: dict) -> float | None:
    """The swing past the centre [mm] after the 1 N·s push; None after a fall or a stop."""
    if summary["fell"] or lg["time"][-1] < PUSH_AT + SHORT + 0.5:
        return None
    return 1e3 * overshoot(lg, PUSH_AT + SHORT)


def largest_sustained(kw: dict) -> float:
    """``_common.largest_sustained_push``'s bisection ([0, 14] N, 0.1 N) with ``survives``."""
    def ok(force: float) -> bool:
        return survives(stand("damping", force, 0.0, 1.5, total=PUSH_AT + 1.5 + 2.5, **kw))

    return bisect(ok, 0.0, 14.0, 0.1, "sustained 1.5 s [N]")


def largest_short(kw: dict, direction: float) -> float:
    """``_common.largest_short_push``'s bisection ([0, 8] N·s, 0.05) with ``survives``."""
    def ok(impulse: float) -> bool:
        return survives(stand("damping", impulse / SHORT, direction, SHORT, total=PUSH_AT + 3.0,
                              **kw))

    return bisect(ok, 0.0, 8.0, 0.05, f"{direction:g} deg short push [N s]")


def evaluate(cand: dict, full: bool) -> dict:
    _patch()
    timer = Timer()
    kw = _kw(cand)
    res: dict[str, Any] = {"candidate": cand}
    s, lg = run_logged(stand("damping", 1.0 / SHORT, 0.0, **kw))
    _, lq = run_logged(stand("damping", 0.0, total=4.0, **kw))
    res.update(recovery_s=s.get("zmp_recovery_time_s"),
               fell_1Ns=s["fell"] or s["duration_s"] < 4.99,
               overshoot_mm=_swing(s, lg),
               rms_mm=1e3 * zmp_rms(lq, 1.5))
    s7, l7 = run_logged(stand("damping", 7.0, 0.0, 1.5, total=PUSH_AT + 4.0, **kw))
    res["fell_7N"] = s7["fell"] or l7["time"][-1] < PUSH_AT + 1.5
    if not res["fell_7N"]:
        b250 = bend(l7, PUSH_AT, PUSH_AT + 0.25)
        b15 = bend(l7, PUSH_AT, PUSH_AT + 1.5)
        res.update({f"7N_250ms_{k}": v for k, v in b250.items()})
        res.update({f"7N_1.5s_{k}": v for k, v in b15.items()})
    res["sustained_N"] = largest_sustained(kw)
    log(f"{json.dumps(cand)}: sustained {res['sustained_N']:.2f} N, recovery "
        f"{fmt(res['recovery_s'], 3)} s ({timer})")
    if full:
        for name, d in DIRECTIONS.items():
            res[f"short_{name}_Ns"] = largest_short(kw, d)
        kn = _kw(cand, noise=True)
        sn, _ = run_logged(stand("damping", 1.0 / SHORT, 0.0, **kn), checks=False)
        qn, lqn = run_logged(stand("damping", 0.0, total=4.0, **kn), checks=False)
        res.update(noise_recovery_s=sn.get("zmp_recovery_time_s"),
                   noise_fell=sn["fell"] or qn["fell"] or sn["duration_s"] < 4.9
                   or qn["duration_s"] < 3.9,
                   noise_rms_mm=1e3 * zmp_rms(lqn, 1.5))
        sq = run(Scenario("squat", duration=20.0, amplitude=0.03, frequency=0.25, zmp="damping",
                          controller=kw["controller"], zmp_gains=kw["zmp_gains"]))
        res.update(squat_fell=sq["fell"] or sq["duration_s"] < 19.9,
                   squat_com_rms_mm=1e3 * sq["com_err_rms_m"],
                   squat_feet_pos_mm=1e3 * sq["feet_pos_err_max_m"],
                   squat_feet_ori_rad=sq["feet_ori_err_max_rad"],
                   squat_zmp_rms_mm=1e3 * sq["zmp_err_rms_m"])
    log(f"{json.dumps(cand)}: {res} ({timer})")
    return res


COLUMNS = [("sustained_N", 2), ("recovery_s", 3), ("overshoot_mm", 1), ("rms_mm", 2),
           ("7N_250ms_tilt_mrad", 0), ("7N_250ms_hip_pitch_mrad", 0), ("7N_1.5s_com_x_mm", 1),
           ("short_forward_Ns", 2), ("short_backward_Ns", 2), ("short_left_Ns", 2),
           ("short_right_Ns", 2), ("noise_rms_mm", 2), ("noise_recovery_s", 3),
           ("noise_fell", 0), ("squat_fell", 0), ("squat_com_rms_mm", 2),
           ("squat_feet_pos_mm", 2), ("squat_feet_ori_rad", 4)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("candidates", nargs="+", help="candidates as JSON")
    ap.add_argument("--full", action="store_true",
                    help="also short pushes, noise and the squat")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--label", default="")
    args = ap.parse_args()
    cands = [json.loads(c) for c in args.candidates]
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(evaluate, cands, [args.full] * len(cands)))
    cols = [c for c in COLUMNS if any(c[0] in r for r in results)]
    print(table(["candidate"] + [c for c, _ in cols],
                [[json.dumps(r["candidate"])] + [fmt(r.get(c), d) for c, d in cols]
                 for r in results]))
    save("stack_stiffness" + (f"_{args.label}" if args.label else ""), results)


if __name__ == "__main__":
    main()

"""Single support and walking on the default (realistic) plant: the issue's targets, measured.

    python experiments/walking.py            # ≈ 30 minutes on 2 cores
    python experiments/walking.py --quick    # one-leg stands and the straight walks only

Runs (each a `wbc run` scenario through the public API, two at a time):
- one leg: the walking stance, CoM onto a sole centre in 1 s, the other foot lifted 2 cm for
  10 s and set down; stance-foot ZMP std, the lifted foot's true load, feet error while lifted,
  the largest q_ref speed (averaged over 0.1 s) during the weight shift;
- walks: straight 12 × 0.05 m, turning 8 × 0.2 rad, sideways 8 × 0.03 m, backward 8 × 0.03 m,
  in place 60 s (pelvis drift), a 0.5 N·s push at the torso mid single support (forward and
  sideways), and a sweep of step length × step time for the fastest walk survived.
Results: Markdown tables on stdout, JSON in out/experiments/walking.json, the logs and figures
of each run in out/experiments/walking/<name>/.
"""

from __future__ import annotations

import argparse
import re
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from _common import OUT, Timer, fmt, log, save, table

from wbc.scenarios import Push, Scenario, run_scenario
from wbc.scenarios.log import read_csv
from wbc.scenarios.registry import scenario_kind
from wbc.scenarios.walk import WALK_START

WALK = scenario_kind("walk")


def walk(**params: Any) -> Scenario:
    """A walk scenario of these parameters, as long as its plan (+ 1 s standing)."""
    extra = params.pop("_", {})
    return Scenario("walk", duration=WALK.duration_for(WALK.Params(**params)), params=params,
                    **extra)


def mid_single_support(step: int, step_time: float = 0.8, double_support: float = 0.2) -> float:
    """[s] the middle of step ``step``'s (1-based) single support in a default command walk."""
    t_lift = 2 * step_time + (step - 1) * step_time + double_support * step_time
    return WALK_START + t_lift + 0.5 * (1 - double_support) * step_time


def one_leg(side: str) -> Scenario:
    shift = 0.044 if side == "left" else -0.044
    return Scenario("stand", duration=15.5, stance="walk", weight_shift=shift, lift_foot=0.02)


def cases(quick: bool) -> dict[str, Scenario]:
    out = {"one leg, left": one_leg("left"), "one leg, right": one_leg("right"),
           "straight 12 × 0.05 m": walk(steps=12, step_length=0.05),
           "straight 12 × 0.05 m at 0.5 s (0.1 m/s)": walk(steps=12, step_length=0.05,
                                                           step_time=0.5)}
    if quick:
        return out
    push_at = mid_single_support(6)
    out.update({
        "turning 8 × 0.2 rad": walk(steps=8, step_length=0.0, turn=0.2),
        "sideways 8 × 0.03 m (double support 0.35)": walk(steps=8, step_length=0.0, lateral=0.03,
                                                           double_support=0.35),
        "backward 8 × 0.03 m": walk(steps=8, step_length=-0.03),
        "in place 60 s": walk(steps=75, step_length=0.0),
        "straight, 0.5 N·s forward push mid single support": walk(
            steps=12, step_length=0.05, _={"push": Push(5.0, 0.0, push_at, 0.1)}),
        "straight, 0.5 N·s sideways push mid single support": walk(
            steps=12, step_length=0.05, _={"push": Push(5.0, 90.0, push_at, 0.1)}),
    })
    for step_time in (0.4, 0.5, 0.6, 0.7, 0.8):
        for length in (0.05, 0.06, 0.07, 0.08):
            out[f"speed: {length:.2f} m at {step_time:.1f} s"] = walk(
                steps=8, step_length=length, step_time=step_time)
    for step_time, length, steps in ((0.3, 0.05, 8), (0.35, 0.05, 8), (0.45, 0.07, 8),
                                     (0.45, 0.08, 8), (0.55, 0.06, 8), (0.65, 0.06, 8),
                                     (0.4, 0.06, 12), (0.5, 0.08, 12)):
        out[f"speed: {length:.2f} m at {step_time:.2f} s, {steps} steps"] = walk(
            steps=steps, step_length=length, step_time=step_time)
    return out


def qref_speed(log: dict[str, np.ndarray], t0: float, t1: float) -> float:
    """Largest joint speed of q_ref [rad/s], averaged over 0.1 s, between t0 and t1."""
    t = log["time"]
    q = np.stack([log[c] for c in log if c.startswith("qref_")], axis=1)
    lag = round(0.1 / (t[1] - t[0]))
    m = np.flatnonzero((t >= t0) & (t <= t1))
    return float(np.max(np.abs(q[m[lag:]] - q[m[:-lag]])) / 0.1)


def measure(name: str, sc: Scenario, folder: Path) -> dict[str, Any]:
    summary = run_scenario(sc, folder, progress=False)
    row: dict[str, Any] = {"name": name, "survived": summary["survived"],
                           "fell": summary["fell"], "settings": summary["settings"]}
    data = read_csv(folder / "log.csv")
    if sc.kind == "stand":
        t = data["time"]
        start, down = 2.5 + 1.0, sc.duration - 2.0
        held = (t >= start + 0.1) & (t < down)
        stance = "left" if sc.weight_shift > 0 else "right"
        lifted = "right" if stance == "left" else "left"
        row.update(
            stance_zmp_std_mm=[1e3 * float(np.nanstd(data[f"zmp_{stance}_{a}"][held])) for a in "xy"],
            lifted_load_sensor_n=float(np.nanmean(data[f"w_{lifted}_raw"][held])),
            lifted_s=float(np.count_nonzero(held) * (t[1] - t[0])),
            feet_err_lifted_mm=1e3 * float(np.max(data["feet_pos_err"][held])),
            feet_ori_lifted_rad=float(np.max(data["feet_ori_err"][held])),
            feet_err_max_mm=1e3 * summary["feet_pos_err_max_m"],
            qref_speed_shift_rad_s=qref_speed(data, 1.0, 2.2),
            lift_off_stance_s=summary["lift_off"][stance]["total_s"],
        )
    else:
        for key in ("steps_done", "distance_m", "planned_distance_m", "speed_mps",
                    "yaw_change_rad", "planned_yaw_change_rad", "zmp_track_rms_m",
                    "zmp_track_rms_single_m", "zmp_track_rms_double_m", "foot_placement_err_max_m",
                    "dq_ref_max_rad_at_switch", "dq_ref_max_rad_elsewhere", "com_err_rms_m",
                    "tick_us_median", "tick_us_p99"):
            row[key] = summary.get(key)
        base = np.stack([data["base_x"], data["base_y"]], axis=1)
        row["pelvis_drift_m"] = float(np.hypot(*(base[-1] - base[0])))
        walking = data["support"] > 0
        row["qref_speed_max_rad_s"] = (qref_speed(data, float(data["time"][walking][0]),
                                                  float(data["time"][walking][-1]))
                                       if walking.any() else None)
    return row


def sole_to_sole() -> dict[str, Any]:
    """The CoM from the right sole centre to the left one in 1 s (a smoothstep), both feet on
    the floor, in the walking stance: the largest q_ref speed (0.1 s mean) of the move."""
    from wbc.scenarios.events import smoothstep
    from wbc.scenarios.loop import build_loop

    loop = build_loop(Scenario("stand", duration=7.0, stance="walk"))
    kin, com = loop.ctrl.kin, loop.ctrl.task("com")
    com.align_to_support = None
    c0 = com.desired.copy()
    d = kin.sole_pose("left")[1] - kin.sole_pose("right")[1]
    d[2] = 0.0
    half = 0.5 * float(np.linalg.norm(d))
    d /= np.linalg.norm(d)
    pos, vel = np.zeros(3), np.zeros(3)

    def reference(t: float) -> tuple[np.ndarray, np.ndarray]:
        (w1, dw1), (w2, dw2) = smoothstep(t - 1.0), smoothstep(t - 3.0)
        pos[:] = c0 + (2 * half * w2 - half * w1) * d
        vel[:] = (2 * half * dw2 - half * dw1) * d
        return pos, vel

    com.reference = reference
    q, t = [], []
    for _ in range(6000):
        q.append(loop.tick().copy())
        t.append(loop.t)
        if loop.sim.fell():
            break
    q, t = np.array(q), np.array(t)
    v = np.abs(q[100:] - q[:-100]) / 0.1
    move = (t[100:] >= 3.0) & (t[100:] <= 4.2)
    return {"qref_speed_max_rad_s": float(v[move].max()), "fell": bool(loop.sim.fell()),
            "faults": [f["kind"] for f in loop.supervisor.faults.to_list()]}


def _job(args: tuple[str, Scenario, Path]) -> dict[str, Any]:
    return measure(*args)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one-leg stands and the straight walk")
    parser.add_argument("--jobs", type=int, default=2, help="runs at a time")
    args = parser.parse_args()
    root = OUT / "walking"
    jobs = [(name, sc, root / re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_"))
            for name, sc in cases(args.quick).items()]
    rows = []
    timer = Timer()
    shift = sole_to_sole()
    print(f"sole centre to sole centre in 1 s: q_ref speed max {shift['qref_speed_max_rad_s']:.2f} "
          f"rad/s (0.1 s mean), fell {shift['fell']}, faults {shift['faults']}\n")
    with ProcessPoolExecutor(args.jobs) as pool:
        for i, row in enumerate(pool.map(_job, jobs), 1):
            log(f"[{i}/{len(jobs)}] {row['name']}: survived {row['survived']}")
            rows.append(row)
    stands = [r for r in rows if "stance_zmp_std_mm" in r]
    walks = [r for r in rows if "steps_done" in r]
    print(table(["one leg", "survived", "stance ZMP std x / y [mm]", "lifted foot load (sensors) [N]",
                 "lifted [s]", "feet err lifted [mm] / [rad]", "feet err max [mm]",
                 "q_ref speed in the shift [rad/s]"],
                [[r["name"], fmt(r["survived"]), "/".join(fmt(v, 2) for v in r["stance_zmp_std_mm"]),
                  fmt(r["lifted_load_sensor_n"], 2), fmt(r["lifted_s"], 1),
                  f"{fmt(r['feet_err_lifted_mm'], 2)} / {fmt(r['feet_ori_lifted_rad'], 4)}",
                  fmt(r["feet_err_max_mm"], 2), fmt(r["qref_speed_shift_rad_s"], 2)] for r in stands]))
    print()
    print(table(["walk", "survived", "steps", "distance / planned [m]", "speed [m/s]",
                 "yaw change / planned [rad]", "ZMP track RMS all / single / double [mm]",
                 "placement max [mm]", "pelvis drift [m]", "q_ref speed max [rad/s]", "tick p99 [µs]"],
                [[r["name"], fmt(r["survived"]), fmt(r["steps_done"], 0),
                  f"{fmt(r['distance_m'], 3)} / {fmt(r['planned_distance_m'], 3)}",
                  fmt(r["speed_mps"], 3),
                  f"{fmt(r['yaw_change_rad'], 2)} / {fmt(r['planned_yaw_change_rad'], 2)}",
                  "/".join(fmt(1e3 * v, 1) if v is not None else "—" for v in
                           (r["zmp_track_rms_m"], r["zmp_track_rms_single_m"], r["zmp_track_rms_double_m"])),
                  fmt(1e3 * r["foot_placement_err_max_m"], 1) if r["foot_placement_err_max_m"] else "—",
                  fmt(r["pelvis_drift_m"], 3), fmt(r["qref_speed_max_rad_s"], 2),
                  fmt(r["tick_us_p99"], 0)] for r in walks]))
    path = save("walking", {"sole_to_sole": shift, "rows": rows, "wall": str(timer)})
    log(f"wrote {path} and {root}/ in {timer}")


if __name__ == "__main__":
    main()

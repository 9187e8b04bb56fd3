"""The paper's ZMP PD (``--zmp paper``): which sign and size of Kp (and Kd) pull the ZMP back
after a 1 N s forward push, in closed loop with the default stack.

    python experiments/paper_pd_gains.py      # ≈ 2 minutes

For each gain set: recovery time (weighted ZMP error back below 1 cm for good), how far the
ZMP swings past the centre on the way back, the ZMP RMS while standing still (1.5-4 s), and
whether the robot fell. ε_ZMP = desired − measured; Kp > 0 moves the CoM reference against the
ZMP offset ("lean into it"), Kp < 0 lets the CoM follow the ZMP for a moment.
"""

from __future__ import annotations

from _common import PUSH_AT, SHORT, Timer, fmt, log, overshoot, run_logged, save, stand, table, zmp_rms

GRID = [
    {"kp": 0.0, "kd": 0.0},
    *({"kp": kp, "kd": 0.0, "error_cutoff_hz": 1.0} for kp in (-1.0, -0.5, -0.3, -0.1, 0.1, 0.3, 0.5)),
    *({"kp": kp, "kd": 0.0, "error_cutoff_hz": 10.0} for kp in (-0.5, -0.3, 0.3, 0.5)),
    *({"kp": -0.3, "kd": kd, "derivative_cutoff_hz": 5.0} for kd in (-0.03, 0.02, 0.04, 0.05, 0.08)),
    {"kp": -0.3, "kd": 0.05, "derivative_cutoff_hz": 20.0},
    {"kp": 0.0, "kd": 0.04, "derivative_cutoff_hz": 5.0},
]


def main() -> None:
    rows, results = [], []
    for gains in GRID:
        timer = Timer()
        s, lg = run_logged(stand("paper", 1.0 / SHORT, 0.0, zmp_gains=gains))
        q, lq = run_logged(stand("paper", 0.0, total=4.0, zmp_gains=gains))
        res = {
            "gains": gains, "fell": s["fell"], "recovery_s": s.get("zmp_recovery_time_s"),
            "overshoot_mm": None if s["fell"] else 1e3 * overshoot(lg, PUSH_AT + SHORT),
            "zmp_rms_quiet_mm": 1e3 * zmp_rms(lq, 1.5), "fell_quiet": q["fell"],
        }
        results.append(res)
        log(f"{gains}: recovery {fmt(res['recovery_s'], 3)} ({timer})")
        rows.append([
            fmt(gains.get("kp", -0.3), 2), fmt(gains.get("kd", 0.04), 3),
            fmt(gains.get("error_cutoff_hz", 1.0), 1), fmt(gains.get("derivative_cutoff_hz", 5.0), 1),
            fmt(res["fell"]), fmt(res["recovery_s"], 3), fmt(res["overshoot_mm"], 1),
            fmt(res["zmp_rms_quiet_mm"], 2),
        ])
    print(table(["Kp", "Kd [s]", "ε low-pass [Hz]", "dε/dt low-pass [Hz]", "fell", "recovery [s]",
                 "swing past centre [mm]", "ZMP RMS standing [mm]"], rows))
    log(f"wrote {save('paper_pd_gains', results)}")


if __name__ == "__main__":
    main()

"""The soak test: a long standing run with sensor noise, judged by minute.

`run_soak` simulates ``duration`` seconds of standing (default 600 s: ten minutes) with noise on
the force sensors (0.3 N) and the encoders (2.4e-5 rad: HOAP-3's 1/209° quantisation step as
white noise, step/√12), under the `SafetySupervisor`, and checks:

- **no fall** and the supervisor never entered its safe state;
- **no fault** detected (the noise must stay below every plausibility threshold);
- **bounded joint drift**: ``drift_rad`` = max over joints and over the last window (minute)
  of ``|q(t) − q(0)|``, q(0) being the posture when the controller started, must stay below
  ``drift_bound`` (default 0.05 rad ≈ 2.9°). ``drift_after_first_window_rad`` measures it from
  the end of the first window instead, which leaves out the start transient (servo sag);
- **steady tick times**: the median and the 99th percentile of the controller tick per window,
  and the watchdog's overruns of the 1 ms budget.

It writes ``soak.json`` (the summary, with one entry per window), ``soak.csv`` (the log at
10 Hz) and ``soak.png`` (drift, tick times, ZMP error per window).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from wbc.exceptions import WbcError
from wbc.validation import real

__all__ = ["SoakError", "run_soak"]


class SoakError(WbcError):
    """A soak test is asked for with bad settings."""


def run_soak(
    duration: float = 600.0,
    out: Path | None = None,
    *,
    force_noise: float = 0.3,
    encoder_noise: float = 2.4e-5,
    seed: int = 0,
    window: float = 60.0,
    drift_bound: float = 0.05,
    zmp: str = "damping",
    log_rate: float = 10.0,
    progress: bool = True,
    plant: str | None = None,
    command_delay: int | None = None,
    model_error: float | None = None,
) -> dict[str, Any]:
    """Run the soak (see the module docstring); returns its summary. ``plant`` (None: the
    scenarios' `DEFAULT_PLANT`), ``command_delay`` and ``model_error`` as in `Scenario`."""
    from wbc.scenarios.runner import run_scenario
    from wbc.scenarios.scenario import DEFAULT_PLANT, Scenario

    duration = real(duration, "soak duration [s]", SoakError, minimum=0.0, maximum=86400.0, strict=True)
    window = real(window, "soak window [s]", SoakError, minimum=0.0, maximum=3600.0, strict=True)
    drift_bound = real(drift_bound, "drift bound [rad]", SoakError, minimum=0.0, maximum=3.2, strict=True)
    window = min(window, duration)
    scenario = Scenario(
        "stand", duration=duration, zmp=zmp, force_noise=force_noise,
        encoder_noise=encoder_noise, seed=seed, log_rate=log_rate,
        plant=DEFAULT_PLANT if plant is None else plant, command_delay=command_delay,
        model_error=model_error,
    ).validate()
    series: dict[str, Any] = {}
    run = run_scenario(scenario, None, progress=progress, series=series)
    log = series["log"]
    t = log.col("time")
    joints = [c[2:] for c in log.columns if c.startswith("q_")]
    q = np.column_stack([log.col(f"q_{j}") for j in joints])
    tick_t = series["time"]
    tick_us = series["tick_us"]
    zmp_err = series["zmp_err"]

    windows = []
    n_win = max(1, math.ceil(t[-1] / window - 1e-9)) if t.size else 0
    for w in range(n_win):
        a, b = w * window, (w + 1) * window
        sel = (tick_t >= a) & (tick_t < b)
        qsel = (t >= a) & (t < b)
        ticks = tick_us[sel]
        err = zmp_err[sel]
        err = err[np.isfinite(err)]
        drift = np.max(np.abs(q[qsel] - q[0]), axis=0) if qsel.any() else np.zeros(len(joints))
        windows.append({
            "start_s": a,
            "tick_us_median": float(np.median(ticks)) if ticks.size else None,
            "tick_us_p99": float(np.percentile(ticks, 99)) if ticks.size else None,
            "tick_us_max": float(np.max(ticks)) if ticks.size else None,
            "overruns": int(np.count_nonzero(ticks > 1000.0)),
            "zmp_err_rms_mm": float(1000 * np.sqrt(np.mean(err**2))) if err.size else None,
            "drift_rad": float(drift.max()),
            "drift_joint": joints[int(np.argmax(drift))],
        })
    last = t >= t[-1] - window + 1e-9 if t.size else np.zeros(0, dtype=bool)
    start = q[0]
    drift = np.max(np.abs(q[last] - start), axis=0)
    ref = q[np.searchsorted(t, min(window, t[-1]))] if t.size else start
    drift_late = np.max(np.abs(q[last] - ref), axis=0)
    worst = int(np.argmax(drift))
    summary = {
        "duration_s": run["duration_s"],
        "force_noise_n": force_noise,
        "encoder_noise_rad": encoder_noise,
        "plant": run["plant"],
        "window_s": window,
        "fell": run["fell"],
        "safe_state": run["safe_state"],
        "faults": run["faults"],
        "drift_rad": float(drift.max()),
        "drift_joint": joints[worst],
        "drift_after_first_window_rad": float(drift_late.max()),
        "drift_bound_rad": drift_bound,
        "drift_definition": "max over joints and over the last window of |q(t) - q(0)|",
        "tick_us_median": run["tick_us_median"],
        "tick_us_p99": run["tick_us_p99"],
        "controller_us_median": run["controller_us_median"],
        "supervisor_overhead_us_median": run["supervisor_overhead_us_median"],
        "watchdog_overruns": run["watchdog_overruns"],
        "limit_violations": run["limit_violations"],
        "nan_commands": run["nan_commands"],
        "zmp_err_rms_m": run["zmp_err_rms_m"],
        "real_time_factor": run["real_time_factor"],
        "windows": windows,
    }
    medians = [w["tick_us_median"] for w in windows if w["tick_us_median"] is not None]
    summary["tick_median_spread"] = (max(medians) / min(medians)) if medians else None
    summary["passed"] = bool(
        not run["fell"] and run["safe_state"] is None and not run["faults"]
        and summary["drift_rad"] <= drift_bound and run["limit_violations"] == 0
    )
    if out is not None:
        from wbc.plots.robustness import save_soak_figure

        out.mkdir(parents=True, exist_ok=True)
        log.write_csv(out / "soak.csv")
        (out / "soak.json").write_text(json.dumps(summary, indent=2) + "\n")
        save_soak_figure(log.as_dict(), summary, out / "soak.png")
    return summary


def format_soak(summary: dict[str, Any]) -> str:
    """One screen: the verdict, the drift and the tick times per window."""
    verdict = "PASSED" if summary["passed"] else "FAILED"
    lines = [
        f"soak {summary['duration_s']:.0f} s (force noise {summary['force_noise_n']:g} N, encoder "
        f"noise {summary['encoder_noise_rad']:g} rad): {verdict}",
        f"  fell: {summary['fell']}; safe state: {summary['safe_state'] is not None}; faults: "
        f"{len(summary['faults'])}; limit violations: {summary['limit_violations']}",
        f"  drift max |q(t) - q(0)| over the last {summary['window_s']:g} s: "
        f"{summary['drift_rad']:.4f} rad ({summary['drift_joint']}), bound "
        f"{summary['drift_bound_rad']:g}; from the end of the first window: "
        f"{summary['drift_after_first_window_rad']:.4f} rad",
        f"  tick {summary['tick_us_median']:.0f} us median, {summary['tick_us_p99']:.0f} us p99; "
        f"watchdog overruns (> 1 ms): {summary['watchdog_overruns']}",
        f"  {'window':>8} {'median us':>10} {'p99 us':>8} {'max us':>8} {'overruns':>8} "
        f"{'ZMP rms mm':>10} {'drift rad':>10}",
    ]
    for w in summary["windows"]:
        lines.append(
            f"  {w['start_s']:>7.0f}s {w['tick_us_median']:>10.0f} {w['tick_us_p99']:>8.0f} "
            f"{w['tick_us_max']:>8.0f} {w['overruns']:>8d} "
            f"{(w['zmp_err_rms_mm'] or float('nan')):>10.2f} {w['drift_rad']:>10.4f}"
        )
    return "\n".join(lines)

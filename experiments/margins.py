"""Margins of the balance controller on the default plant: command delay and model error.

- **Delay margin** per regulator mode: the command delay of the default plant is set to
  0, 1, …, ``--max-delay`` ticks; each run stands 6 s with a 1 N·s forward push at 2 s, with
  the plausibility checks off (nothing fades the regulator: this measures the regulator, not
  the supervisor). A delay passes when the run survives (no fall, no safe state, no limit
  cycle: `wbc.scenarios.metrics`) and each foot's ZMP recovers (1 cm band, for good). The
  margin is the largest delay up to which every delay passes.
- **Model error**: ``--seeds`` seeds of the plant's mass/CoM error at ±``--model-error``, each
  standing 5 s with the same push, supervisor on; how many survive and recover.

Writes ``out/experiments/margins_delay.csv``, ``margins_model_error.csv`` and
``docs/figures/margins.png``. Runs in parallel (``--jobs``, default: the CPUs); about
4 minutes on 2 cores.
    python experiments/margins.py [--max-delay 14] [--seeds 20] [--model-error 0.1]
"""

from __future__ import annotations

import argparse
import csv
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from _common import OUT, log

from wbc.scenarios import Push, Scenario, run_scenario

MODES = ("off", "paper", "damping")
PUSH = Push(10.0, 0.0, 2.0, 0.1)  # 1 N·s forward


def _delay_run(args: tuple[str, int]) -> dict:
    mode, delay = args
    s = run_scenario(Scenario("stand", duration=6.0, zmp=mode, push=PUSH, command_delay=delay),
                     None, progress=False, checks=False, figures=False)
    return {"mode": mode, "delay_ticks": delay, "survived": s["survived"],
            "oscillating": s["oscillating"], "recovery_s": s["zmp_recovery_time_s"],
            "zmp_std_last_s_mm": _largest_std(s["zmp_std_last_s_m"])}


def _largest_std(stds: dict) -> float:
    """The largest of the feet's ZMP std (x, y) over the last second [mm] (NaN: not judged)."""
    values = [v for side in stds.values() for v in (side or []) if v is not None and v == v]
    return 1e3 * max(values) if values else float("nan")


def _model_error_run(args: tuple[str, int, float]) -> dict:
    mode, seed, error = args
    s = run_scenario(Scenario("stand", duration=5.0, zmp=mode, push=PUSH, model_error=error,
                              seed=seed), None, progress=False, figures=False)
    return {"mode": mode, "seed": seed, "model_error": error, "survived": s["survived"],
            "recovery_s": s["zmp_recovery_time_s"], "zmp_err_rms_mm": 1e3 * s["zmp_err_rms_m"]}


def _map(fn, items, jobs: int, what: str) -> list[dict]:
    ctx = multiprocessing.get_context("spawn")
    out = []
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        for i, row in enumerate(pool.map(fn, items), 1):
            out.append(row)
            log(f"{what}: {i}/{len(items)}")
    return out


def _write(name: str, rows: list[dict]) -> Path:
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / name
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-delay", type=int, default=14)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--model-error", type=float, default=0.1)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    delays = _map(_delay_run, [(m, d) for m in MODES for d in range(args.max_delay + 1)],
                  args.jobs, "delay runs")
    log(f"wrote {_write('margins_delay.csv', delays)}")
    errors = _map(_model_error_run, [(m, s, args.model_error) for m in MODES
                                     for s in range(args.seeds)], args.jobs, "model-error runs")
    log(f"wrote {_write('margins_model_error.csv', errors)}")
    print(f"{'mode':8} {'delay margin [ticks]':>20} {'recovery at 2 ticks':>20}   "
          f"model error ±{args.model_error:.0%}: stand and recover")
    for mode in MODES:
        rows = sorted((r for r in delays if r["mode"] == mode), key=lambda r: r["delay_ticks"])
        margin = -1
        for r in rows:
            if not (r["survived"] and r["recovery_s"] is not None):
                break
            margin = r["delay_ticks"]
        at2 = next(r["recovery_s"] for r in rows if r["delay_ticks"] == 2)
        ok = [r for r in errors if r["mode"] == mode and r["survived"]
              and r["recovery_s"] is not None]
        n = sum(r["mode"] == mode for r in errors)
        print(f"{mode:8} {margin if margin < args.max_delay else f'>= {margin}':>20} "
              f"{'none' if at2 is None else f'{at2:.3f} s':>20}   {len(ok)} of {n}")
    _figure(delays)
    return 0


def _figure(delays: list[dict]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    for mode, color in zip(MODES, ("tab:gray", "tab:orange", "tab:blue"), strict=True):
        rows = sorted((r for r in delays if r["mode"] == mode), key=lambda r: r["delay_ticks"])
        d = [r["delay_ticks"] for r in rows]
        rec = [r["recovery_s"] if r["recovery_s"] is not None else float("nan") for r in rows]
        a.plot(d, rec, "o-", color=color, label=mode)
        bad = [r["delay_ticks"] for r in rows if not r["survived"] or r["recovery_s"] is None]
        a.plot(bad, [0.02] * len(bad), "x", color=color, ms=9)
        b.semilogy(d, [max(r["zmp_std_last_s_mm"], 1e-3) for r in rows], "o-", color=color,
                   label=mode)
    a.set_xlabel("command delay [ticks of 1 ms]")
    a.set_ylabel("ZMP recovery after 1 N·s [s]")
    a.set_title("recovery (x: limit cycle, fall or no recovery)")
    a.legend()
    b.axhline(3.0, color="k", lw=0.6, ls="--", label="limit-cycle threshold")
    b.set_xlabel("command delay [ticks of 1 ms]")
    b.set_ylabel("largest foot ZMP std, last second [mm]")
    b.set_title("default plant, checks off (nothing fades the regulator)")
    b.legend()
    fig.tight_layout()
    path = Path(__file__).resolve().parent.parent / "docs" / "figures" / "margins.png"
    fig.savefig(path, dpi=110)
    log(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(main())

"""Tuning the damping regulator for sustained forward forces: per gain set, the largest
forward force held 1.5 s (bisection), the recovery after a 1 N·s forward push and its swing
past the centre, the standing ZMP RMS, optionally the short pushes forward and backward and
the same with sensor noise (checks off).

    python experiments/zmp_sustained.py '{"kv": 0.8}' '{"kv": 0.8, "ki": 5}' [--short] [--noise]

Gain sets run in parallel (``--jobs``, default 2). Markdown on stdout, JSON in
out/experiments/zmp_sustained_<label>.json.
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor

from _common import (
    NOISE,
    PUSH_AT,
    SHORT,
    Timer,
    bisect,
    fmt,
    log,
    overshoot,
    run_logged,
    save,
    stand,
    survives,
    table,
    zmp_rms,
)


def evaluate(gains: dict, short: bool, noise: bool, lo: float, hi: float,
             mode: str = "damping", sideways: bool = False, sustained_on: bool = True) -> dict:
    timer = Timer()
    kw = dict(zmp_gains=gains, **(NOISE if noise else {}))
    checks = not noise
    s, lg = run_logged(stand(mode, 1.0 / SHORT, 0.0, **kw), checks=checks)
    _, lq = run_logged(stand(mode, 0.0, total=4.0, **kw), checks=checks)
    res = {"gains": gains, "noise": noise,
           "recovery_s": s.get("zmp_recovery_time_s"), "fell_1Ns": s["fell"],
           "overshoot_mm": None if s["fell"] else 1e3 * overshoot(lg, PUSH_AT + SHORT),
           "rms_mm": 1e3 * zmp_rms(lq, 1.5)}

    def sustained(force: float) -> bool:
        return survives(stand(mode, force, 0.0, 1.5, total=PUSH_AT + 4.0, **kw), checks)

    if sustained_on:
        res["sustained_N"] = bisect(sustained, lo, hi, 0.1, f"{json.dumps(gains)} sustained")
    pushes = ((("fwd", 0.0, 1.5, 3.0), ("bwd", 180.0, 1.5, 3.0)) if short else ())
    pushes += ((("left", 90.0, 3.5, 6.0), ("right", -90.0, 3.5, 6.0)) if sideways else ())
    for name, d, a, b in pushes:
        def ok(imp: float, d: float = d) -> bool:
            return survives(stand(mode, imp / SHORT, d, SHORT, total=PUSH_AT + 3.0, **kw),
                            checks)
        res[f"short_{name}_Ns"] = bisect(ok, a, b, 0.05, f"{json.dumps(gains)} {name}")
    log(f"{json.dumps(gains)}{' noise' if noise else ''}: {res} ({timer})")
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("gains", nargs="+", help="zmp_gains as JSON, one per gain set")
    ap.add_argument("--mode", default="damping")
    ap.add_argument("--short", action="store_true", help="also the short pushes fwd/bwd")
    ap.add_argument("--sideways", action="store_true", help="also the short pushes left/right")
    ap.add_argument("--noise", action="store_true", help="with sensor noise (checks off)")
    ap.add_argument("--lo", type=float, default=5.0)
    ap.add_argument("--hi", type=float, default=11.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--label", default="")
    args = ap.parse_args()
    sets = [json.loads(g) for g in args.gains]
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(evaluate, sets, [args.short] * len(sets),
                                [args.noise] * len(sets), [args.lo] * len(sets),
                                [args.hi] * len(sets), [args.mode] * len(sets),
                                [args.sideways] * len(sets)))
    report(results, "zmp_sustained" + (f"_{args.label}" if args.label else ""))


def report(results: list[dict], name: str) -> None:
    """The Markdown table on stdout, the JSON in out/experiments/NAME.json."""
    cols = [("recovery_s", 3), ("overshoot_mm", 1), ("rms_mm", 2), ("sustained_N", 2),
            ("short_fwd_Ns", 2), ("short_bwd_Ns", 2), ("short_left_Ns", 2),
            ("short_right_Ns", 2)]
    cols = [c for c in cols if any(c[0] in r for r in results)]
    print(table(["gains"] + [c for c, _ in cols],
                [[json.dumps(r["gains"]) + (" + noise" if r["noise"] else "")]
                 + [fmt(r.get(c), d) for c, d in cols] for r in results]))
    save(name, results)


if __name__ == "__main__":
    main()

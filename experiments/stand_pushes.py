"""Standing under pushes: per regulator mode, the ZMP recovery after a 1 N s forward push,
the largest short (0.1 s) push survived in each direction and the largest forward force
survived when sustained for 1.5 s, with and without sensor noise.

    python experiments/stand_pushes.py                 # the three modes, default plant
    python experiments/stand_pushes.py --plant ideal   # the same on the ideal plant
    python experiments/stand_pushes.py --quick         # recovery and sustained force only
    python experiments/stand_pushes.py --mode damping --gains '{"ki": 5}' --label old

Bisections run the simulation repeatedly (≈ 2 s of wall time per 5 s run on this machine):
a full table takes ≈ 10 minutes. Results: a Markdown table on stdout, JSON in
out/experiments/stand_pushes*.json.
"""

from __future__ import annotations

import argparse
import json

from _common import (
    DIRECTIONS,
    NOISE,
    PUSH_AT,
    SHORT,
    Timer,
    fmt,
    largest_short_push,
    largest_sustained_push,
    log,
    overshoot,
    run_logged,
    save,
    stand,
    table,
    zmp_rms,
)


def evaluate(mode: str, gains: dict, controller: dict, noise: dict, quick: bool,
             checks: bool = True) -> dict:
    kw = dict(zmp_gains=gains, controller=controller, **noise)
    timer = Timer()
    summary, lg = run_logged(stand(mode, 1.0 / SHORT, 0.0, **kw), checks=checks)
    quiet, lq = run_logged(stand(mode, 0.0, total=4.0, **kw), checks=checks)
    res = {
        "mode": mode, "gains": gains, "controller": controller, "plant": noise.get("plant"),
        "noise": "encoder_noise" in noise,
        "recovery_1Ns_forward_s": summary.get("zmp_recovery_time_s"),
        "fell_1Ns_forward": summary["fell"],
        "peak_after_push_mm": 1e3 * summary["zmp_err_peak_after_push_m"],
        "overshoot_mm": None if summary["fell"] else 1e3 * overshoot(lg, PUSH_AT + SHORT),
        "zmp_rms_quiet_mm": 1e3 * zmp_rms(lq, 1.5),
        "zmp_rms_quiet_whole_run_mm": 1e3 * quiet["zmp_err_rms_m"],
        "zmp_rms_after_push_mm": None if summary["fell"] else 1e3 * zmp_rms(lg, PUSH_AT + 1.1),
    }
    log(f"{mode} {json.dumps(gains)}{' noise' if 'encoder_noise' in noise else ''}: recovery "
        f"{fmt(res['recovery_1Ns_forward_s'], 3)} s ({timer})")
    res["sustained_1p5s_forward_N"] = largest_sustained_push(mode, tol=0.1, checks=checks, **kw)
    if not quick:
        for name, direction in DIRECTIONS.items():
            res[f"short_push_{name}_Ns"] = largest_short_push(mode, direction, tol=0.05,
                                                              checks=checks, **kw)
    log(f"  done in {timer}")
    return res


COLUMNS = [
    ("recovery_1Ns_forward_s", "recovery after 1 N s fwd [s]", 3),
    ("overshoot_mm", "ZMP swing past centre [mm]", 1),
    ("zmp_rms_quiet_mm", "ZMP RMS standing [mm]", 2),
    ("sustained_1p5s_forward_N", "sustained 1.5 s fwd [N]", 2),
    ("short_push_forward_Ns", "short push fwd [N s]", 2),
    ("short_push_backward_Ns", "bwd [N s]", 2),
    ("short_push_left_Ns", "left [N s]", 2),
    ("short_push_right_Ns", "right [N s]", 2),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mode", action="append", help="off, paper, damping (repeatable)")
    ap.add_argument("--gains", default="{}", help="zmp_gains as JSON (with a single --mode)")
    ap.add_argument("--controller", default="{}", help="stack options as JSON (wbc.controller.build_stack)")
    ap.add_argument("--label", default="")
    ap.add_argument("--quick", action="store_true", help="no short-push bisections")
    ap.add_argument("--noise", choices=["no", "yes", "both"], default="no",
                    help="yes: 0.3 N force and 0.5 mrad encoder noise on top of the plant's")
    ap.add_argument("--plant", choices=["default", "ideal"], default="default",
                    help="the simulated plant (the ideal one for comparison)")
    ap.add_argument("--no-checks", action="store_true",
                    help="run without the safety supervisor's plausibility checks (raw readings "
                         "to the controller; with noise the supervisor otherwise fades the "
                         "regulator out)")
    args = ap.parse_args()
    modes = args.mode or ["off", "paper", "damping"]
    gains = json.loads(args.gains)
    controller = json.loads(args.controller)
    noises = [dict(n, plant=args.plant)
              for n in {"no": [{}], "yes": [NOISE], "both": [{}, NOISE]}[args.noise]]
    results = []
    for noise in noises:
        for mode in modes:
            results.append(evaluate(mode, gains, controller, noise, args.quick,
                                    checks=not args.no_checks))
    cols = [c for c in COLUMNS if any(c[0] in r for r in results)]
    rows = [[r["mode"] + (" + noise" if r["noise"] else "")]
            + [fmt(r.get(k), d) for k, _, d in cols] for r in results]
    print(table(["mode"] + [h for _, h, _ in cols], rows))
    print(f"\ngains {json.dumps(gains)}, controller {json.dumps(controller)}, "
          f"checks {'off' if args.no_checks else 'on'}")
    print(f"plant {args.plant}")
    path = save("stand_pushes" + (f"_{args.label}" if args.label else "") + f"_{args.plant}",
                results)
    log(f"wrote {path}")


if __name__ == "__main__":
    main()

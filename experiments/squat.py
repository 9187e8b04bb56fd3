"""The squat (3 cm at 0.25 Hz for 20 s): the issue's metrics per regulator mode, with and
without sensor noise, and an ablation of what made the squat track.

    python experiments/squat.py            # ≈ 4 minutes
    python experiments/squat.py --quick    # the default controller only

Metrics (run summary): CoM error RMS and max, feet relative pose error max (position,
orientation), the periodicity (max |q(t) − q(t − T)| over the last cycle), the ZMP error RMS.
Results: Markdown tables on stdout, JSON in out/experiments/squat.json.
"""

from __future__ import annotations

import argparse

from _common import NOISE, Scenario, Timer, fmt, log, run, save, table

#: the paper's stack as written, then the fixes added one at a time (the last is the default)
_LITERAL = {"posture": False, "sag_compensation": False, "solver_damping": 0.02,
            "solver_threshold": 0.04, "com_lead": 0.0, "align_to_support": None}
_STEPS = [
    ("+ upper-body posture and pelvis orientation tasks", {"posture": True}),
    ("+ servo-sag compensation (model forces)", {"sag_compensation": "model"}),
    ("+ solver damping 0.005 / 0.01 m/rad", {"solver_damping": 0.005, "solver_threshold": 0.01}),
    ("+ CoM feedforward lead 0.04 s", {"com_lead": 0.04}),
    ("+ CoM target onto the support centre (= default)", {"align_to_support": 0.5}),
]
ABLATION = [("paper's stack as written (paper_stack)", dict(_LITERAL))]
for _label, _change in _STEPS:
    ABLATION.append((_label, {**ABLATION[-1][1], **_change}))
ABLATION += [
    ("default, sag compensation from the measured forces", {"sag_compensation": "measured"}),
    ("default without the posture tasks", {"posture": False}),
    ("default without sag compensation", {"sag_compensation": False}),
    ("default without the lead (one-tick feedforward)", {"com_lead": 0.0}),
    ("default with the solver's generic damping 0.02 / 0.04",
     {"solver_damping": 0.02, "solver_threshold": 0.04}),
]


def metrics(summary: dict) -> list[str]:
    return [
        fmt(summary["fell"]),
        fmt(1e3 * summary["com_err_rms_m"], 2), fmt(1e3 * summary["com_err_max_m"], 2),
        fmt(1e3 * summary["feet_pos_err_max_m"], 2), fmt(summary["feet_ori_err_max_rad"], 4),
        f"{summary['periodicity_rad']:.1e}" if summary["periodicity_rad"] is not None else "—",
        fmt(1e3 * summary["zmp_err_rms_m"], 2),
    ]


HEADER = ["fell", "CoM RMS [mm]", "CoM max [mm]", "feet pos max [mm]", "feet ori max [rad]",
          "periodicity [rad]", "ZMP RMS [mm]"]


def squat(zmp: str = "damping", controller: dict | None = None, noise: dict | None = None,
          checks: bool = True) -> dict:
    timer = Timer()
    sc = Scenario("squat", duration=20.0, amplitude=0.03, frequency=0.25, zmp=zmp,
                  controller=controller or {}, **(noise or {}))
    summary = run(sc, checks)
    log(f"  squat {zmp} {controller or {}}{' noise' if noise else ''}"
        f"{'' if checks else ' (no checks)'}: CoM RMS {1e3 * summary['com_err_rms_m']:.2f} mm "
        f"({timer})")
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    results: dict = {"modes": [], "ablation": []}
    rows = []
    runs = [("damping", {}, True)] if args.quick else [
        (mode, noise, checks) for mode in ("off", "paper", "damping")
        for noise, checks in (({}, True), (NOISE, True), (NOISE, False))
    ]
    for mode, noise, checks in runs:
        s = squat(mode, None, noise, checks)
        label = mode + (" + noise" if noise else "") + ("" if checks else " (no checks)")
        results["modes"].append({"mode": mode, "noise": bool(noise), "checks": checks,
                                 "summary": s})
        rows.append([label, *metrics(s)])
    print(table(["mode", *HEADER], rows))
    if not args.quick:
        rows = []
        for label, controller in ABLATION:
            s = squat("damping", controller)
            results["ablation"].append({"variant": label, "controller": controller,
                                        "summary": s})
            rows.append([label, *metrics(s)])
        print()
        print(table(["controller (damping regulator)", *HEADER], rows))
    path = save("squat", results)
    log(f"wrote {path}")


if __name__ == "__main__":
    main()

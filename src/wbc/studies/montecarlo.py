"""Monte-Carlo robustness: the standing robot, pushed once, on a randomly varied plant per trial.

Trial i draws, from its own generator ``default_rng([seed, i])`` (so trial i is the same
whatever the number of trials), in this order: the model error fraction, the command delay,
the extra force-sensor and encoder noise, the push direction and impulse, and the trial's
plant seed (which draws the bodies' mass/CoM errors, the force-sensor biases of the profile's
``force_bias_std``, and the noise). The push lasts ``push_duration`` from ``push_at``; the run
goes on ``after`` seconds. A trial passes when it survives (``summary["survived"]``: no fall,
no safe state, no limit cycle).

Not varied, because the plant cannot: ground friction (`MujocoRobot` takes one, but neither
`Scenario` nor `PlantProfile` pass it on) and servo stiffness (not modelled per run).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wbc.studies.study import Study, StudyError, StudyResult, run_study
from wbc.studies.trials import Trial, push_scenario, scenario_row, stand_command

__all__ = ["DRAWN", "MC_SCHEMA", "MonteCarlo", "monte_carlo_study", "run_mc_trial", "summarize",
           "wilson_interval"]

#: the drawn parameters: column → (label, unit)
DRAWN: dict[str, tuple[str, str]] = {
    "model_error": ("model error", "fraction"),
    "mass_error": ("total mass error (realised)", "fraction"),
    "com_shift_rms_m": ("body CoM shift RMS (realised)", "m"),
    "command_delay": ("command delay", "ticks"),
    "force_noise": ("extra force noise", "N"),
    "force_bias_rms_n": ("force bias RMS (realised)", "N"),
    "encoder_noise": ("extra encoder noise", "rad"),
    "push_direction": ("push direction", "deg"),
    "push_impulse": ("push impulse", "N s"),
}

MC_SCHEMA: dict[str, str] = {
    "trial": "int", "trial_id": "str", "seed": "int", "model_error": "float",
    "mass_error": "float", "com_shift_rms_m": "float", "command_delay": "int",
    "force_noise": "float", "force_bias_rms_n": "float", "encoder_noise": "float",
    "push_direction": "float", "push_impulse": "float", "push_force": "float",
    "survived": "bool", "fell": "bool", "safe_state_s": "float", "oscillating": "bool",
    "fall_time_s": "float", "recovery_time_s": "float", "peak_zmp_err_m": "float",
    "zmp_err_rms_m": "float", "limit_violations": "int", "faults": "str", "command": "str",
}


def _range(name: str, lo: float, hi: float, maximum: float) -> None:
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi <= maximum):
        raise StudyError(f"montecarlo {name} range must be 0 <= LO <= HI <= {maximum:g}, got {lo:g}:{hi:g}")


@dataclass(frozen=True)
class MonteCarlo:
    """The distributions of a Monte-Carlo study (uniform in each closed range ``(lo, hi)``).

    model_error [fraction] (the profile's is 0.05); command_delay [ticks], whole numbers (the
    profile's is 2); force_noise [N] and encoder_noise [rad] add to the profile's; impulse
    [N·s] of a push of ``push_duration`` [s] from ``push_at`` [s], direction [deg]; ``after``
    [s] of simulation after the push; ``zmp``: the regulator; ``plant``: the profile.
    """

    trials: int = 200
    seed: int = 0
    model_error: tuple[float, float] = (0.0, 0.10)
    command_delay: tuple[int, int] = (1, 4)
    force_noise: tuple[float, float] = (0.0, 0.5)
    encoder_noise: tuple[float, float] = (0.0, 5e-5)
    impulse: tuple[float, float] = (0.5, 2.5)
    direction: tuple[float, float] = (0.0, 360.0)
    push_duration: float = 0.1
    push_at: float = 1.0
    after: float = 2.5
    zmp: str = "damping"
    plant: str = "default"

    def validate(self) -> MonteCarlo:
        from wbc.controller.zmp_regulation import REGULATORS
        from wbc.sim.plant import PLANT_NAMES

        if isinstance(self.trials, bool) or not isinstance(self.trials, int) or not 1 <= self.trials <= 10**7:
            raise StudyError(f"montecarlo trials must be a whole number in 1..1e7, got {self.trials!r}")
        _range("model error", *self.model_error, 0.5)
        _range("command delay", *self.command_delay, 1000)
        if any(int(v) != v for v in self.command_delay):
            raise StudyError(f"montecarlo command delay range must be whole ticks, got {self.command_delay}")
        _range("force noise", *self.force_noise, 100.0)
        _range("encoder noise", *self.encoder_noise, 0.1)
        _range("impulse", *self.impulse, 50.0)
        lo, hi = self.direction
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise StudyError(f"montecarlo direction range must be LO <= HI [deg], got {lo:g}:{hi:g}")
        for name, v in (("push duration", self.push_duration), ("push time", self.push_at),
                        ("time after the push", self.after)):
            if not (math.isfinite(v) and 0 < v <= 60):
                raise StudyError(f"montecarlo {name} must be in (0, 60] s, got {v!r}")
        if self.impulse[1] / self.push_duration > 500:
            raise StudyError("montecarlo impulse / push duration exceeds the 500 N push limit")
        if self.zmp not in REGULATORS:
            raise StudyError(f"unknown ZMP mode {self.zmp!r}; choose one of {', '.join(REGULATORS)}")
        if self.plant not in PLANT_NAMES:
            raise StudyError(f"unknown plant {self.plant!r}; choose one of {', '.join(PLANT_NAMES)}")
        return self

    def draw(self, i: int) -> dict[str, Any]:
        """The parameters of trial ``i`` (independent of the number of trials)."""
        rng = np.random.default_rng([int(self.seed) & 0xFFFFFFFF, int(i)])
        model_error = float(rng.uniform(*self.model_error))
        delay = int(rng.integers(int(self.command_delay[0]), int(self.command_delay[1]) + 1))
        force_noise = float(rng.uniform(*self.force_noise))
        encoder_noise = float(rng.uniform(*self.encoder_noise))
        direction = float(rng.uniform(*self.direction))
        impulse = float(rng.uniform(*self.impulse))
        seed = int(rng.integers(0, 2**31 - 1))
        return {
            "duration": self.push_at + self.push_duration + self.after, "zmp": self.zmp,
            "plant": self.plant, "seed": seed, "model_error": model_error, "command_delay": delay,
            "force_noise": force_noise, "encoder_noise": encoder_noise,
            "push_force": impulse / self.push_duration, "push_direction": direction,
            "push_at": self.push_at, "push_duration": self.push_duration,
        }

    def settings(self) -> dict[str, Any]:
        """What makes two studies the same (everything but the number of trials)."""
        d = asdict(self)
        d.pop("trials")
        return d


def _realised(p: dict[str, Any]) -> dict[str, float]:
    """The model and bias errors trial ``p`` applies (the plant's own draws, `wbc.sim.plant`)."""
    from wbc.model import load_robot
    from wbc.sim.plant import force_bias, perturb_bodies
    from wbc.sim.scene import build_scene, side_pads

    scenario = push_scenario(p)
    robot = load_robot(scenario.robot)
    profile = scenario.validate().plant_profile(robot)
    spec = build_scene(robot)
    masses = np.array([b.mass for b in list(spec.bodies)[1:] if b.mass > 0.0])
    changes = perturb_bodies(spec, profile.model_error, scenario.seed)
    out = {"mass_error": 0.0, "com_shift_rms_m": 0.0}
    if changes:
        factors = np.array([c["mass_factor"] for c in changes])
        shifts = np.array([np.linalg.norm(c["com_shift_m"]) for c in changes])
        out["mass_error"] = float(np.sum(masses * (factors - 1.0)) / np.sum(masses))
        out["com_shift_rms_m"] = float(np.sqrt(np.sum(masses * shifts**2) / np.sum(masses)))
    n = sum(len(side_pads(robot, side)) for side in ("left", "right"))
    bias = force_bias(profile.force_bias_std, n, scenario.seed)
    out["force_bias_rms_n"] = float(np.sqrt(np.mean(bias**2))) if n else 0.0
    return out


def run_mc_trial(trial: Trial) -> dict[str, Any]:
    """Simulate one Monte-Carlo trial; its row (`MC_SCHEMA`)."""
    from wbc.scenarios.runner import run_scenario

    p = trial.params
    summary = run_scenario(push_scenario(p), None, progress=False, figures=False)
    return {
        "seed": p["seed"], "model_error": p["model_error"], **_realised(p),
        "command_delay": p["command_delay"], "force_noise": p["force_noise"],
        "encoder_noise": p["encoder_noise"], "push_direction": p["push_direction"],
        "push_impulse": p["push_force"] * p["push_duration"], "push_force": p["push_force"],
        **scenario_row(summary), "command": stand_command(p),
    }


def monte_carlo_study(mc: MonteCarlo) -> Study:
    """The study of ``mc`` (checked), table ``montecarlo``."""
    mc.validate()
    trials = [Trial(i, mc.draw(i)) for i in range(mc.trials)]
    return Study("montecarlo", "montecarlo", trials, run_mc_trial, MC_SCHEMA, mc.settings())


def wilson_interval(passed: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a pass rate (95 % for the default z); (0, 1) for n = 0."""
    if n <= 0:
        return 0.0, 1.0
    p = passed / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _severity(r: dict[str, Any]) -> tuple:
    """Sort key, worst first: failed before passed; then earliest fall or safe state; then the
    largest peak ZMP error."""
    end = r["fall_time_s"] if r["fall_time_s"] is not None else r["safe_state_s"]
    return (bool(r["survived"]), math.inf if end is None else end, -(r["peak_zmp_err_m"] or 0.0))


def summarize(rows: list[dict[str, Any]], worst: int = 5) -> dict[str, Any]:
    """Pass rate, its 95 % Wilson interval, and the ``worst`` trials with their replay commands."""
    n = len(rows)
    passed = sum(bool(r["survived"]) for r in rows)
    lo, hi = wilson_interval(passed, n)
    cases = sorted(rows, key=_severity)[:worst]
    return {
        "trials": n, "passed": passed, "pass_rate": passed / n if n else float("nan"),
        "wilson95": [lo, hi],
        "failures": {"fell": sum(bool(r["fell"]) for r in rows),
                     "safe_state_without_fall": sum(r["safe_state_s"] is not None and not r["fell"]
                                                    for r in rows),
                     "oscillating": sum(bool(r["oscillating"]) for r in rows)},
        "worst": [{k: r[k] for k in ("trial", "survived", "fell", "fall_time_s", "safe_state_s",
                                     "oscillating", "peak_zmp_err_m", "push_impulse",
                                     "push_direction", "model_error", "command_delay", "command")}
                  for r in cases],
    }


def run_monte_carlo(
    mc: MonteCarlo, out: Path, engine: Any = None, *, progress: bool = True
) -> tuple[StudyResult, dict[str, Any]]:
    """Run ``mc`` into ``out``: ``montecarlo.csv``/``.parquet``, ``montecarlo.json`` (the
    summary) and ``montecarlo.png`` (pass/fail against each drawn parameter)."""
    from wbc.studies.plots import save_predictors

    study = monte_carlo_study(mc)
    result = run_study(study, out, engine, progress=progress)
    summary = summarize(result.rows)
    summary.update(settings=asdict(mc), engine=result.engine, workers=result.workers,
                   wall_s=result.wall_s, ran_now=result.ran, resumed=result.skipped,
                   trial_s_mean=float(np.mean(result.trial_s)) if result.trial_s else None,
                   trial_cpu_s_mean=float(np.mean(result.trial_cpu_s)) if result.trial_cpu_s else None)
    out.mkdir(parents=True, exist_ok=True)
    (out / "montecarlo.json").write_text(json.dumps(summary, indent=2) + "\n")
    save_predictors(result.rows, DRAWN, out / "montecarlo.png")
    return result, summary


def format_summary(summary: dict[str, Any]) -> str:
    """The pass rate and the worst cases, for the terminal."""
    lo, hi = summary["wilson95"]
    f = summary["failures"]
    lines = [f"Monte-Carlo: {summary['passed']}/{summary['trials']} trials survived, pass rate "
             f"{100 * summary['pass_rate']:.1f} % (95 % Wilson interval {100 * lo:.1f}-{100 * hi:.1f} %); "
             f"failures: {f['fell']} fell, {f['safe_state_without_fall']} safe state without a fall, "
             f"{f['oscillating']} oscillating (a limit cycle)",
             "  worst trials (replay with the command):"]
    for w in summary["worst"]:
        outcome = ("survived" if w["survived"] else
                   f"fell at {w['fall_time_s']:.2f} s" if w["fell"] else
                   f"safe state at {w['safe_state_s']:.2f} s" if w["safe_state_s"] is not None
                   else "oscillating")
        peak = w["peak_zmp_err_m"]
        lines.append(f"  #{w['trial']}: {outcome}, {w['push_impulse']:.2f} N s at "
                     f"{w['push_direction']:.0f} deg, model error {100 * w['model_error']:.1f} %, "
                     f"delay {w['command_delay']}, peak ZMP error "
                     f"{'n/a' if peak is None else f'{1000 * peak:.1f} mm'}")
        lines.append(f"      {w['command']}")
    return "\n".join(lines)

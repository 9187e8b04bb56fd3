"""Study engines, side by side on one machine: the old hand-written pool against the study
runner on a local pool and on a local Ray instance (the same push grid), 1 against 2 workers,
and each engine's per-trial overhead (trials that do nothing).

    python benchmarks/studies_scaling.py [--grid subset|coarse] [--out out/bench_studies]

Writes ``studies_scaling.json`` (and prints it). ``subset``: the coarse grid's 8 directions ×
impulses 1 and 3 N·s, damping only (16 runs of 3.6 s simulated).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import time
from pathlib import Path

from wbc.studies.trials import Trial


def noop(trial: Trial) -> dict:
    """A trial that does nothing: the engine's own cost."""
    return {"x": float(trial.params["x"])}


def _grid(name: str):
    from dataclasses import replace

    from wbc.scenarios.sweep import GRIDS

    if name == "coarse":
        return GRIDS["coarse"]
    return replace(GRIDS["coarse"], impulses=(1.0, 3.0), forces=(), modes=("damping",))


def _load() -> float:
    return os.getloadavg()[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", choices=("subset", "coarse"), default="subset")
    parser.add_argument("--out", default="out/bench_studies")
    parser.add_argument("--noop", type=int, default=400, help="no-op trials for the overhead")
    parser.add_argument("--repeat", type=int, default=2, help="interleaved repeats of each engine")
    args = parser.parse_args()
    from dataclasses import replace

    import ray

    from wbc.scenarios.sweep import run_cases
    from wbc.studies import LocalEngine, RayEngine, Study, run_study
    from wbc.studies.pushes import push_study

    out = Path(args.out)
    shutil.rmtree(out, ignore_errors=True)
    grid = _grid(args.grid)
    cases = [replace(c, plant="default") for c in grid.cases()]
    res: dict = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                             "processor": platform.processor() or platform.machine()},
                 "grid": args.grid, "runs": len(cases), "timings": {}}

    def record(name: str, wall: float, rows=None, trial_s=None) -> None:
        entry = {"wall_s": round(wall, 2), "load1_after": round(_load(), 2)}
        if trial_s:
            entry["trial_s_mean"] = round(sum(trial_s) / len(trial_s), 3)
        res["timings"][name] = entry
        print(name, entry, flush=True)

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    t0 = time.perf_counter()
    run_study(push_study(cases[:2]), None, RayEngine(), progress=False)  # workers up, kernels loaded
    res["ray_init_and_warm_s"] = round(time.perf_counter() - t0, 2)

    def old_pool(rep: int):
        return run_cases(cases, jobs=2, progress=False), None

    def study(engine, name: str):
        def go(rep: int):
            r = run_study(push_study(cases), out / f"{name}_{rep}", engine, progress=False)
            return r.rows, (r.trial_s, r.trial_cpu_s)
        return go

    runs = {"old_pool_2": old_pool, "study_local_2": study(LocalEngine(2), "local2"),
            "study_ray_2": study(RayEngine(), "ray2"), "study_local_1": study(LocalEngine(1), "local1")}
    walls: dict[str, list[float]] = {k: [] for k in runs}
    rows: dict[str, list] = {}
    for rep in range(args.repeat):  # interleaved: the other users' load hits every engine alike
        for name, go in runs.items():
            t0 = time.perf_counter()
            got, trial_s = go(rep)
            walls[name].append(round(time.perf_counter() - t0, 2))
            rows[name] = got
            res["timings"][name] = {"wall_s": walls[name], "load1_now": round(_load(), 2)}
            if trial_s:
                wall, cpu = trial_s
                res["timings"][name]["trial_s_mean"] = round(sum(wall) / len(wall), 3)
                res["timings"][name]["trial_cpu_s_mean"] = round(sum(cpu) / len(cpu), 3)
            print(name, res["timings"][name], flush=True)
    strip = [{k: v for k, v in r.items() if k not in ("trial", "trial_id")} for r in rows["study_local_2"]]
    res["same_rows_old_new"] = strip == rows["old_pool_2"]
    res["same_table_local_ray"] = (
        (out / "local2_0" / "pushes.csv").read_text() == (out / "ray2_0" / "pushes.csv").read_text())

    trials = [Trial(i, {"x": i}) for i in range(args.noop)]
    noop_study = Study("noop", "noop", trials, noop, {"trial": "int", "trial_id": "str", "x": "float"})
    t0 = time.perf_counter()
    run_study(noop_study, None, RayEngine(), progress=False)
    record("noop_ray_2", time.perf_counter() - t0)
    ray.shutdown()
    t0 = time.perf_counter()
    run_study(noop_study, None, LocalEngine(2), progress=False)
    record("noop_local_2", time.perf_counter() - t0)
    t0 = time.perf_counter()
    run_study(noop_study, out / "noop_table", LocalEngine(1), progress=False)
    record("noop_table_1", time.perf_counter() - t0)

    t = {k: min(v) for k, v in walls.items()}  # the least disturbed repeat of each
    res["ratios (best of repeats)"] = {
        "study_local_2 / old_pool_2": round(t["study_local_2"] / t["old_pool_2"], 3),
        "study_ray_2 / study_local_2": round(t["study_ray_2"] / t["study_local_2"], 3),
        "speed-up 2 workers / 1": round(t["study_local_1"] / t["study_local_2"], 3),
    }
    t = res["timings"]
    res["per_trial_overhead_ms"] = {
        name: round(1000 * t[f"noop_{name}"]["wall_s"] / args.noop, 2)
        for name in ("ray_2", "local_2", "table_1")}
    out.mkdir(parents=True, exist_ok=True)
    (out / "studies_scaling.json").write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()

"""wbc.studies: the table (append, resume, cut-off line), the runner on both engines (the same
rows), resume after an interruption, Monte-Carlo summaries and replay, gain studies, the CLI."""

from __future__ import annotations

import math
import shlex
import shutil
from dataclasses import replace

import pyarrow.parquet as pq
import pytest

from wbc.studies import LocalEngine, Study, StudyError, StudyTable, TableError, Trial, run_study
from wbc.studies.gains import GainStudy, aggregate, best_point, parse_param, run_gains
from wbc.studies.montecarlo import MonteCarlo, monte_carlo_study, summarize, wilson_interval

SCHEMA = {"trial": "int", "trial_id": "str", "x": "float", "ok": "bool", "note": "str", "n": "int"}

#: a tiny Monte-Carlo study: 0.9 s runs (≈ 1.5 s of wall time each once a worker is warm)
TINY = MonteCarlo(trials=3, push_at=0.3, after=0.5)


def fake_run(trial: Trial) -> dict:
    """A trial without simulation (module level: picklable)."""
    x = trial.params["x"]
    return {"x": x, "ok": x < 2, "note": "" if x else "zero", "n": None if x == 1 else int(x)}


class Interrupt:
    """Runs ``before`` trials, then raises KeyboardInterrupt (Ctrl-C in the middle of a study)."""

    def __init__(self, before: int):
        self.before, self.calls = before, 0

    def __call__(self, trial: Trial) -> dict:
        self.calls += 1
        if self.calls > self.before:
            raise KeyboardInterrupt
        return fake_run(trial)


def _study(n: int, run=fake_run) -> Study:
    return Study("fake", "fake", [Trial(i, {"x": float(i)}) for i in range(n)], run, SCHEMA)


def test_table_rows_survive_a_reopen_typed_and_a_cut_off_line_is_dropped(tmp_path):
    table = StudyTable(tmp_path, "t", SCHEMA)
    rows = [{"trial": i, "trial_id": f"id{i}", "x": 0.1 * i, "ok": i % 2 == 0,
             "note": "a,b" if i else "", "n": None if i == 1 else i} for i in (2, 0, 1)]
    for r in rows:
        table.append(r)
    table.close()
    with open(tmp_path / "t.csv", "a") as f:
        f.write("3,id3,0.3")  # killed mid-line
    again = StudyTable(tmp_path, "t", SCHEMA)
    assert again.rows == rows and again.done() == {"id0", "id1", "id2"}
    assert again.finish() == sorted(rows, key=lambda r: r["trial"])
    back = pq.read_table(tmp_path / "t.parquet").to_pylist()
    assert back == sorted(rows, key=lambda r: r["trial"])
    assert back[1]["n"] is None and back[0]["note"] == "" and back[2]["x"] == 0.1 * 2


def test_a_table_of_other_columns_is_refused(tmp_path):
    (tmp_path / "t.csv").write_text("a,b\n1,2\n")
    with pytest.raises(TableError, match="choose another --out"):
        StudyTable(tmp_path, "t", SCHEMA)


def test_an_interrupted_study_leaves_a_readable_table_and_resumes(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run_study(_study(4, Interrupt(2)), tmp_path, LocalEngine(1), progress=False)
    assert len(pq.read_table(tmp_path / "fake.parquet")) == 2
    assert len((tmp_path / "fake.csv").read_text().splitlines()) == 3
    counted = Interrupt(10)
    result = run_study(_study(4, counted), tmp_path, LocalEngine(1), progress=False)
    assert (result.ran, result.skipped, counted.calls) == (2, 2, 2)
    rows = pq.read_table(tmp_path / "fake.parquet").to_pylist()
    assert [r["trial"] for r in rows] == [0, 1, 2, 3] == [r["trial"] for r in result.rows]
    assert len({r["trial_id"] for r in rows}) == 4


def test_a_folder_of_another_study_is_refused(tmp_path):
    run_study(_study(1), tmp_path, LocalEngine(1), progress=False)
    other = _study(1)
    other.settings = {"grid": "fine"}
    with pytest.raises(StudyError, match="another study"):
        run_study(other, tmp_path, LocalEngine(1), progress=False)


def test_the_process_pool_gives_the_rows_of_the_trials_in_trial_order(tmp_path):
    result = run_study(_study(6), tmp_path, LocalEngine(2), progress=False)
    assert [r["trial"] for r in result.rows] == list(range(6))
    assert [r["ok"] for r in result.rows] == [True, True, False, False, False, False]


def test_wilson_interval():
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0
    assert wilson_interval(20, 20)[0] == pytest.approx(0.8389, abs=1e-4)


def test_monte_carlo_draws_do_not_depend_on_the_number_of_trials():
    a = monte_carlo_study(MonteCarlo(trials=3)).trials
    b = monte_carlo_study(MonteCarlo(trials=5)).trials
    assert [t.params for t in a] == [t.params for t in b[:3]]
    assert len({t.params["seed"] for t in b}) == 5
    for t in b:
        p = t.params
        assert 0 <= p["model_error"] <= 0.1 and p["command_delay"] in (1, 2, 3, 4)
        assert 0.5 <= p["push_force"] * p["push_duration"] <= 2.5
    other = monte_carlo_study(MonteCarlo(trials=3, seed=1)).trials
    assert other[0].params != a[0].params


@pytest.mark.parametrize("kwargs", [{"trials": 0}, {"model_error": (0.2, 0.1)},
                                    {"command_delay": (1.5, 2)}, {"impulse": (0.0, 80.0)},
                                    {"zmp": "pid"}])
def test_bad_monte_carlo_settings_are_refused(kwargs):
    with pytest.raises(StudyError):
        MonteCarlo(**kwargs).validate()


@pytest.fixture(scope="module")
def tiny_local(tmp_path_factory):
    """The tiny study on the local pool, resumed: 2 trials first, then all 3."""
    out = tmp_path_factory.mktemp("mc_local")
    first = run_study(monte_carlo_study(replace(TINY, trials=2)), out,
                      LocalEngine(2), progress=False)
    full = run_study(monte_carlo_study(TINY), out, LocalEngine(2), progress=False)
    return out, first, full


def test_a_rerun_runs_only_the_new_trials(tiny_local):
    out, first, full = tiny_local
    assert (first.ran, first.skipped) == (2, 0) and (full.ran, full.skipped) == (1, 2)
    rows = pq.read_table(out / "montecarlo.parquet").to_pylist()
    assert [r["trial"] for r in rows] == [0, 1, 2] and len({r["trial_id"] for r in rows}) == 3
    assert all(r["limit_violations"] == 0 for r in rows)
    assert all(r["peak_zmp_err_m"] > 0.002 for r in rows)  # each was really pushed


def test_the_replay_command_reproduces_a_trial(tiny_local):
    from wbc.cli import _scenario_from_args, build_parser
    from wbc.scenarios.runner import run_scenario

    _, _, full = tiny_local
    row = full.rows[0]
    argv = shlex.split(row["command"])[1:]
    assert argv[:2] == ["run", "stand"]
    args = build_parser().parse_args(argv)
    summary = run_scenario(_scenario_from_args(args), None, progress=False, figures=False)
    assert summary["survived"] == row["survived"]
    assert summary["zmp_err_peak_after_push_m"] == row["peak_zmp_err_m"]
    s = summarize(full.rows, worst=2)
    assert s["trials"] == 3 and len(s["worst"]) == 2 and s["worst"][0]["command"].startswith("wbc run")


def test_ray_gives_the_same_table_as_the_process_pool(tiny_local, tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install -e '.[ray]')")
    from wbc.studies import RayEngine

    out, _, _ = tiny_local
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        result = run_study(monte_carlo_study(TINY), tmp_path, RayEngine(), progress=False)
    finally:
        ray.shutdown()
    assert (result.ran, result.engine, result.workers) == (3, "ray", 2)
    assert pq.read_table(tmp_path / "montecarlo.parquet").equals(pq.read_table(out / "montecarlo.parquet"))
    assert (tmp_path / "montecarlo.csv").read_text() == (out / "montecarlo.csv").read_text()


def test_gain_parameters_parse_to_values_and_pairs():
    assert parse_param("kv=0.1:0.6:6").values == pytest.approx((0.1, 0.2, 0.3, 0.4, 0.5, 0.6))
    pair = parse_param("kv=0.2,0.1:0.6,0.3:3")
    assert pair.values == ((0.2, 0.1), (0.4, 0.2), (0.6, 0.3)) and pair.columns == ("kv_x", "kv_y")
    for bad in ("kv", "kv=1:2", "kv=a:2:3", "kv=1,2:3:4", "kv=1:2:0"):
        with pytest.raises(StudyError):
            parse_param(bad)
    with pytest.raises(StudyError, match="unknown gain"):
        GainStudy((parse_param("kq=1:2:2"),)).validate()
    with pytest.raises(StudyError, match="objective"):
        GainStudy((parse_param("kv=0.1:0.2:2"),), objective="speed").validate()


def test_aggregate_takes_the_worst_direction_and_the_best_point():
    study = GainStudy((parse_param("kv=0.1:0.2:2"),))
    rows = [{"point": 0, "kv": 0.1, "objective": 0.3}, {"point": 0, "kv": 0.1, "objective": 0.5},
            {"point": 1, "kv": 0.2, "objective": 0.4}, {"point": 1, "kv": 0.2, "objective": 0.2}]
    points = aggregate(rows, study)
    assert [p["objective"] for p in points] == [0.5, 0.4]
    assert best_point(points, "recovery")["kv"] == 0.2
    rows[3]["objective"] = None
    assert aggregate(rows, study)[1]["objective"] is None


def test_a_tiny_gain_study_writes_its_table_and_figure(tmp_path):
    study = GainStudy((parse_param("kv=0.2,0.1:0.35,0.15:2"),), objective="zmp_rms", stand_s=0.6)
    result, points, best = run_gains(study, tmp_path, LocalEngine(1), progress=False)
    assert result.ran == 2 and len(points) == 2
    assert all(0 < p["objective"] < 0.02 for p in points) and best in points
    rows = pq.read_table(tmp_path / "gains.parquet").to_pylist()
    assert [r["kv_x"] for r in rows] == [0.2, 0.35] and not math.isnan(rows[0]["zmp_err_rms_m"])
    assert (tmp_path / "gains.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    ("argv", "needle"),
    [(["sweep", "montecarlo", "--model-error", "0.1"], "--model-error is for wbc sweep pushes"),
     (["sweep", "montecarlo", "--impulse-range", "2"], "--impulse-range must be LO:HI"),
     (["sweep", "montecarlo", "--delay-range", "1:2.5"], "whole numbers"),
     (["sweep", "pushes", "--param", "kv=1:2:2"], "--param and --objective are for wbc sweep gains"),
     (["sweep", "gains", "--param", "kv=1:2"], "NAME=LO:HI:COUNT"),
     (["sweep", "gains"], "at least one --param"),
     (["sweep", "gains", "--param", "kv=0.1:0.2:2", "--zmp", "off"], "needs a ZMP regulator"),
     (["sweep", "pushes", "--address", "auto"], "--address is for --engine ray")],
)
def test_study_user_errors_are_one_line_before_any_run(capsys, tmp_path, argv, needle):
    from wbc.cli import main

    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    shutil.rmtree(tmp_path / "o", ignore_errors=True)

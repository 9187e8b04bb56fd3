"""The push-recovery sweep (grid, parallel runs, table, polar plot) and the soak test."""

from __future__ import annotations

import json

import numpy as np
import pytest

from wbc.scenarios.soak import SoakError, format_soak, run_soak
from wbc.scenarios.sweep import (
    GRIDS,
    PushCase,
    SweepError,
    SweepGrid,
    largest_survived,
    read_table,
    run_cases,
    write_table,
)
from wbc.studies.pushes import sweep_pushes


def _row(d, kind, strength, zmp, fell):
    duration = 0.1 if kind == "short" else 1.5
    force = strength / duration if kind == "short" else strength
    return {"direction_deg": d, "kind": kind, "duration_s": duration, "force_n": force,
            "impulse_ns": force * duration, "zmp": zmp, "fell": fell, "fall_time_s": None,
            "recovery_time_s": None if fell else 0.3, "peak_zmp_err_m": 0.03, "safe_state_s": None,
            "faults": "", "limit_violations": 0}


SYNTHETIC = [
    _row(d, "short", s, z, s > limit)
    for d, base in ((0.0, 2.0), (90.0, 4.0), (180.0, 2.0), (270.0, 4.0))
    for z, limit in (("off", base - 0.5), ("damping", base))
    for s in (1.0, 1.5, 2.0, 3.0, 4.0, 5.0)
] + [_row(0.0, "sustained", f, "damping", f > 8) for f in (2.0, 4.0, 8.0, 10.0)]


def test_largest_survived_is_capped_by_the_first_fall():
    assert largest_survived(SYNTHETIC, "short", "damping") == {0.0: 2.0, 90.0: 4.0, 180.0: 2.0,
                                                               270.0: 4.0}
    assert largest_survived(SYNTHETIC, "short", "off")[90.0] == 3.0
    assert largest_survived(SYNTHETIC, "sustained", "damping") == {0.0: 8.0}
    odd = [_row(0.0, "short", 1.0, "off", True), _row(0.0, "short", 2.0, "off", False)]
    assert largest_survived(odd, "short", "off") == {0.0: 0.0}


def test_table_round_trip_and_polar_plot(tmp_path):
    from wbc.plots.robustness import save_push_map

    path = write_table(SYNTHETIC, tmp_path / "pushes.csv")
    back = read_table(path)
    assert len(back) == len(SYNTHETIC) and back[0]["fell"] is False
    assert back[-1]["force_n"] == 10.0 and back[0]["recovery_time_s"] == 0.3
    header = path.read_text().splitlines()[0].split(",")
    for col in ("direction_deg", "duration_s", "force_n", "impulse_ns", "zmp", "fell",
                "recovery_time_s", "peak_zmp_err_m"):
        assert col in header
    largest = {k: {m: largest_survived(back, k, m) for m in ("damping", "off")}
               for k in ("short", "sustained")}
    png = save_push_map(largest, tmp_path / "push_map.png")
    assert png.stat().st_size > 20_000


def test_grids_have_at_least_eight_directions_and_both_kinds():
    for name in ("coarse", "fine"):
        grid = GRIDS[name].validate()
        assert len(grid.directions) >= 8 and grid.impulses and grid.forces
        assert grid.short_duration == pytest.approx(0.1) and grid.sustained_duration >= 1.0
        assert set(grid.modes) == {"off", "damping"}
    assert len(GRIDS["fine"].cases()) > len(GRIDS["coarse"].cases())


@pytest.mark.parametrize(
    ("grid", "message"),
    [(SweepGrid((), (1.0,), ()), "at least one direction"),
     (SweepGrid((0.0,), (-1.0,), ()), "impulses must be > 0"),
     (SweepGrid((float("nan"),), (1.0,), ()), "finite"),
     (SweepGrid((0.0,), (1.0,), (), modes=("pid",)), "unknown ZMP mode")],
)
def test_bad_grids_are_refused(grid, message):
    with pytest.raises(SweepError, match=message):
        grid.validate()


def test_bad_jobs_and_grid_names_are_refused():
    with pytest.raises(SweepError, match="jobs"):
        run_cases([], jobs=0)
    with pytest.raises(SweepError, match="unknown grid"):
        sweep_pushes("huge")


def fake_run(case: PushCase) -> dict:
    """Stands in for a simulation in the process-pool test (module level: picklable)."""
    return _row(case.direction, case.kind, case.impulse, case.zmp, case.impulse > 2.0)


def test_cases_run_in_parallel_processes_and_keep_their_order():
    cases = [PushCase(d, 0.1, 10.0 * s, "damping") for d in (0.0, 45.0) for s in (1.0, 2.0, 3.0)]
    rows = run_cases(cases, jobs=2, progress=False, run=fake_run)
    assert [(r["direction_deg"], r["impulse_ns"]) for r in rows] == [
        (c.direction, pytest.approx(c.impulse)) for c in cases]
    assert [r["fell"] for r in rows] == [False, False, True] * 2


def test_a_small_real_sweep_survives_one_newton_second_all_around(tmp_path):
    grid = SweepGrid(directions=tuple(np.arange(8) * 45.0), impulses=(1.0,), forces=(),
                     modes=("damping",), push_at=0.3, after=0.5)
    result = sweep_pushes(grid, tmp_path, jobs=1, progress=False)
    assert len(result.rows) == 8
    assert all(not r["fell"] and r["limit_violations"] == 0 for r in result.rows)
    assert all(r["peak_zmp_err_m"] > 0.005 for r in result.rows)
    assert set(result.largest["short"]["damping"].values()) == {1.0}
    info = json.loads((tmp_path / "sweep.json").read_text())
    assert info["runs"] == 8 and info["limit_violations"] == 0
    assert (tmp_path / "push_map.png").stat().st_size > 20_000
    assert len((tmp_path / "pushes.csv").read_text().splitlines()) == 9


def test_a_short_soak_stands_without_fault_and_reports_drift_and_tick_times(tmp_path):
    summary = run_soak(5.0, tmp_path, window=1.0, progress=False)
    assert not summary["fell"] and summary["safe_state"] is None and summary["faults"] == []
    assert summary["limit_violations"] == 0 and summary["nan_commands"] == 0
    assert len(summary["windows"]) == 5
    assert 0.0 < summary["drift_rad"] < summary["drift_bound_rad"]
    assert summary["passed"]
    assert [w["start_s"] for w in summary["windows"]] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert all(w["tick_us_median"] is not None for w in summary["windows"])  # each has ticks
    assert json.loads((tmp_path / "soak.json").read_text())["duration_s"] == pytest.approx(5.0)
    assert (tmp_path / "soak.png").stat().st_size > 20_000
    assert "PASSED" in format_soak(summary)


@pytest.mark.parametrize("kwargs", [{"duration": 0.0}, {"duration": float("nan")},
                                    {"duration": 5.0, "window": -1.0},
                                    {"duration": 5.0, "drift_bound": 0.0}])
def test_bad_soak_settings_are_refused(kwargs):
    with pytest.raises(SoakError):
        run_soak(progress=False, **kwargs)

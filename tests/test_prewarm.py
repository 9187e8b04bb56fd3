"""The second process of a first run: its plan is what a run compiles, the run waits for it
once where it would compile, and it marks each kernel done."""

from __future__ import annotations

import pytest

from wbc import kernels
from wbc.controller import prewarm

pytestmark = pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="needs numba")


@kernels.njit
def _twice(x):
    return 2.0 * x


def test_a_kernel_waits_once_for_the_other_process_then_compiles():
    from numba.core import types

    calls = []
    kernels.await_compile(_twice, (types.int64,), lambda: calls.append("int"))  # not called
    kernels.await_compile(_twice, (types.float64,), lambda: calls.append("float"))
    assert _twice(1.5) == 3.0 and calls == ["float"]
    assert _twice(2.5) == 5.0 and calls == ["float"]


def test_the_plan_is_what_a_default_stand_run_compiles():
    from wbc.scenarios.runner import run_scenario
    from wbc.scenarios.scenario import Scenario

    run_scenario(Scenario("stand", duration=0.02), None, figures=False, progress=False)
    for kernel, args in prewarm.plan():
        cached = kernel._cache._cache_file._load_index()  # numba's index: (signature, ...)
        assert any(tuple(key[0]) == tuple(args) for key in cached), kernel.py_func.__name__


def test_the_second_process_marks_each_kernel_and_cleans_up(tmp_path, monkeypatch):
    from numba.core import types

    folder = tmp_path / "marks"
    folder.mkdir()
    monkeypatch.setattr(prewarm, "plan", lambda: ((_twice, (types.float64,)),) * 2)
    prewarm._compile_all(folder)
    assert _twice.signatures and not folder.exists()

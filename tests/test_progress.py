"""The progress line: its rate leaves the warm-up out, and the compile notice."""

from __future__ import annotations

import os

import pytest

from wbc import kernels
from wbc.scenarios import progress
from wbc.scenarios.progress import Progress, compile_notice, kernels_cached


class _Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_the_rate_leaves_the_warm_up_ticks_out(monkeypatch, capsys):
    clock = _Clock()
    monkeypatch.setattr(progress.time, "perf_counter", clock)
    bar = Progress(1010, "stand", dt=0.001)
    bar.tty = False
    clock.now = 5.0  # 10 ticks took 5 s (compiling)
    bar.restart_rate(10)
    clock.now = 5.5  # the next 1000 ticks (1 s simulated) took 0.5 s
    bar.update(1010)
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert "1.0 s sim" in line and " 2.0x real time" in line, line


def test_kernels_cached_follows_numbas_index_files(tmp_path, monkeypatch):
    source = tmp_path / "kernels.py"
    source.write_text("# kernels\n")
    monkeypatch.setattr(kernels, "__file__", str(source))
    monkeypatch.setattr(kernels, "ENABLED", True)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    assert not kernels_cached()
    assert "compiling the numba kernels" in (compile_notice() or "")
    index = tmp_path / "__pycache__" / "kernels.log3-101.py311.nbi"
    index.parent.mkdir()
    index.write_bytes(b"")
    stamp = source.stat().st_mtime
    os.utime(index, (stamp + 1, stamp + 1))
    assert kernels_cached() and compile_notice() is None
    stale = index.with_name("kernels.removed_kernel-7.py311.nbi")  # a kernel deleted since
    stale.write_bytes(b"")
    os.utime(stale, (stamp - 10, stamp - 10))
    assert kernels_cached()
    os.utime(source, (stamp + 2, stamp + 2))  # the source changed since: numba recompiles
    assert not kernels_cached()


@pytest.mark.parametrize("quiet", [False, True])
def test_run_says_it_compiles_before_it_starts(tmp_path, monkeypatch, capsys, quiet):
    from wbc.cli import main

    monkeypatch.setattr(progress, "kernels_cached", lambda: False)
    monkeypatch.setattr(progress, "_announced", False)
    args = ["run", "stand", "--duration", "0.2", "--out", str(tmp_path)]
    assert main(args + (["--quiet"] if quiet else [])) == 0
    err = capsys.readouterr().err.splitlines()
    if quiet:
        assert not any("compiling" in line for line in err)
    else:
        assert err[0].startswith("compiling the numba kernels"), err[:2]


def test_kernels_cached_finds_numbas_cache_dir(tmp_path, monkeypatch):
    from numba.core.caching import _CacheLocator

    source = tmp_path / "src" / "kernels.py"
    source.parent.mkdir()
    source.write_text("# kernels\n")
    monkeypatch.setattr(kernels, "__file__", str(source))
    monkeypatch.setattr(kernels, "ENABLED", True)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    assert not kernels_cached()
    beside = source.parent / "__pycache__" / "kernels.log3-101.py311.nbi"
    beside.parent.mkdir()
    beside.write_bytes(b"")  # an index beside the source: numba does not read it then
    assert not kernels_cached()
    folder = tmp_path / "cache" / _CacheLocator.get_suitable_cache_subpath(str(source))
    folder.mkdir(parents=True)
    (folder / "kernels.log3-101.py311.nbi").write_bytes(b"")
    assert kernels_cached()


def test_a_run_announces_the_compile_before_it_builds_the_loop(monkeypatch):
    """Building the loop (settle, the controller's reset) runs the first kernels: the notice
    must come before it, or a fresh install sits silent for the whole compile."""
    from wbc.scenarios import runner
    from wbc.scenarios.scenario import Scenario

    monkeypatch.setattr(progress, "kernels_cached", lambda: False)
    monkeypatch.setattr(progress, "_announced", False)
    seen = []
    build = runner.build_loop

    def spy(*args, **kwargs):
        seen.append(progress._announced)
        return build(*args, **kwargs)

    monkeypatch.setattr(runner, "build_loop", spy)
    runner.run_scenario(Scenario("stand", duration=0.05), None, figures=False)
    assert seen == [True]

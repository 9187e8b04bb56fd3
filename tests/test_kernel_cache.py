"""The on-disk kernel cache is dropped when any kernel source changes: numba alone keeps a
cached caller whose callee changed in another file."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from wbc import kernel_cache

numba = pytest.importorskip("numba")


def _package(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "callee.py").write_text("from numba import njit\n\n@njit(cache=True)\n"
                                   "def value():\n    return 1\n")
    (pkg / "caller.py").write_text("from numba import njit\nfrom pkg.callee import value\n\n"
                                   "@njit(cache=True)\ndef call():\n    return value()\n")
    (pkg / "plain.py").write_text("X = 1\n")
    return pkg


def _call(tmp_path, invalidate: bool) -> int:
    pkg = str(tmp_path / "pkg")
    code = textwrap.dedent(f"""
        import pathlib, numba
        from wbc import kernel_cache
        if {invalidate}:
            kernel_cache.invalidate_stale(numba.__version__, pathlib.Path({pkg!r}))
        from pkg.caller import call
        print(call())
    """)
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
               NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True)
    return int(out.stdout.split()[-1])


def test_a_changed_callee_in_another_file_is_recompiled(tmp_path):
    pkg = _package(tmp_path)
    assert _call(tmp_path, invalidate=True) == 1
    assert _call(tmp_path, invalidate=True) == 1  # cached, stamp current
    (pkg / "callee.py").write_text((pkg / "callee.py").read_text().replace("return 1", "return 2"))
    assert _call(tmp_path, invalidate=True) == 2


def test_the_stamp_deletes_only_when_the_sources_change(tmp_path, monkeypatch):
    pkg = _package(tmp_path)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    sources = kernel_cache.kernel_sources(pkg)
    assert [p.name for p in sources] == ["callee.py", "caller.py"]  # not the plain module

    def fake_cache():
        files = []
        for source in sources:
            folder = kernel_cache.cache_folders(source)[0]
            folder.mkdir(parents=True, exist_ok=True)
            for suffix in ("nbi", "nbc"):
                f = folder / f"{source.stem}.fn-3.py311.{suffix}"
                f.write_bytes(b"")
                files.append(f)
        return files

    files = fake_cache()
    assert kernel_cache.invalidate_stale("0.68", pkg)  # no stamp yet: everything goes
    assert not any(f.exists() for f in files)
    files = fake_cache()
    assert not kernel_cache.invalidate_stale("0.68", pkg)  # stamped: kept
    assert all(f.exists() for f in files)
    (pkg / "plain.py").write_text("X = 2\n")  # no compiled code: no recompile
    assert not kernel_cache.invalidate_stale("0.68", pkg)
    assert kernel_cache.invalidate_stale("0.69", pkg)  # another numba version: dropped
    assert not any(f.exists() for f in files)
    files = fake_cache()
    (pkg / "callee.py").write_text((pkg / "callee.py").read_text() + "# edited\n")
    assert kernel_cache.invalidate_stale("0.69", pkg)
    assert not any(f.exists() for f in files)


def test_wbcs_own_kernels_are_all_found():
    names = {str(p.relative_to(kernel_cache.PACKAGE)) for p in kernel_cache.kernel_sources()}
    for expected in ("kernels.py", "solver/compiled.py", "controller/fused.py",
                     "controller/fused_default_kernel.py", "sensing/compiled.py",
                     "model/compiled.py", "tasks/compiled.py"):
        assert expected in names, names

"""The switch between the compiled kernels of the 1 kHz tick (numba) and plain NumPy, the
decorator that compiles them, and two helpers several layers share.

In Python a control tick costs what its *calls* cost: each NumPy or Pinocchio call is about a
microsecond of overhead, whatever the (tiny) arithmetic of a 6 × 28 Jacobian. Compiled kernels
fuse the small linear algebra of one tick into a handful of calls. Each layer keeps its kernels
beside its NumPy reference: ``wbc.model.compiled``, ``wbc.tasks.compiled``,
``wbc.solver.compiled``, ``wbc.sensing.compiled`` (ZMP estimate, filters, encoder and fall
checks), ``wbc.controller.compiled`` (regulators, sag model, command limits and check),
``wbc.sim.compiled`` (pad forces, command clip); this module holds the switch (``ENABLED``,
``resolve``, ``njit``), ``all_within``, ``copy_finite``, and ``await_compile`` (a first run's
second compiling process: ``wbc.controller.prewarm``).

Why numba: it compiles these loops to machine code from the Python source, ships wheels for
every platform Pinocchio and MuJoCo ship for, and caches the compiled code on disk
(``cache=True``), so only the very first run on a machine pays the compile (a few seconds).
A C extension would need a compiler in every install; Cython the same; JAX and PyTorch are
far heavier and their per-call dispatch costs more than the arithmetic saved.

The plain NumPy implementation stays, as the reference and as the fallback: every user of
these kernels (``Kinematics``, ``RecursiveSolver``, the tasks, ``WholeBodyController``) takes
``jit=False`` to use it, and ``ENABLED`` is False when numba is missing or the environment
variable ``WBC_NO_JIT`` is set (to anything but ``0``/empty). The kernels return a status
instead of raising; on anything unusual (NaN, inf, values so extreme that the NumPy path
rescales them) the caller redoes the step with the NumPy path, which raises the documented
errors. So the two paths agree to rounding (tests check 1e-10) and fail the same way.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from contextlib import contextmanager

from wbc.kernel_cache import invalidate_stale

try:  # numba is a runtime dependency, but the package stays usable without it
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is absent
    numba = None
    HAVE_NUMBA = False

ENABLED: bool = HAVE_NUMBA and os.environ.get("WBC_NO_JIT", "") in ("", "0")
"""True when the compiled kernels are used by default."""

if HAVE_NUMBA:  # before any kernel is loaded: no cached caller outlives a changed callee
    invalidate_stale(numba.__version__)

__all__ = ["ENABLED", "HAVE_NUMBA", "disabled", "resolve"]


def resolve(jit: bool | None) -> bool:
    """The effective switch for a ``jit`` argument: None = the default (``ENABLED``)."""
    if jit is None:
        return ENABLED
    return bool(jit) and HAVE_NUMBA


@contextmanager
def disabled() -> Iterator[None]:
    """Within this block ``ENABLED`` is False: objects built here default to the NumPy path
    (each object chooses its backend once, when it is built: ``jit=None`` resolves to
    ``ENABLED`` then). For reference runs and tests."""
    global ENABLED
    saved = ENABLED
    ENABLED = False
    try:
        yield
    finally:
        ENABLED = saved


if HAVE_NUMBA:
    from numba.core import types as _types
    from numba.core.registry import CPUDispatcher
    from numba.core.sigutils import normalize_signature

    def _plain(t):
        return _types.unliteral(t) if isinstance(t, _types.IntegerLiteral) else t

    class _Dispatcher(CPUDispatcher):
        """numba's dispatcher, but a call from compiled code with a literal integer compiles
        one version for int64, not one per literal (``_view(packed, 3)``: 37 versions)."""

        def get_call_template(self, args, kws):
            return super().get_call_template(tuple(_plain(a) for a in args),
                                             {k: _plain(v) for k, v in kws.items()})

        def compile(self, sig):
            awaited = _awaited.get(self)
            if awaited is not None and tuple(normalize_signature(sig)[0]) == awaited[0]:
                del _awaited[self]
                if awaited[0] not in self.overloads:
                    awaited[1]()  # another process compiles it into the cache: numba loads it
            return super().compile(sig)


_awaited: dict = {}


def await_compile(kernel, args: tuple, wait) -> None:
    """Before ``kernel`` compiles for the argument types ``args``, call ``wait()`` once (a
    second process compiles it into the shared cache meanwhile: `wbc.controller.prewarm`)."""
    if HAVE_NUMBA:
        _awaited[kernel] = (tuple(args), wait)


def compile_with(**options):
    """The decorator that compiles a kernel with numba's ``options`` (cached on disk, one
    version per type of integer argument); the plain function without numba."""

    def decorate(fn):
        if not HAVE_NUMBA:
            return fn
        disp = _Dispatcher(py_func=fn, locals={},
                           targetoptions={"nopython": True, "boundscheck": None, **options})
        disp.enable_caching()
        return disp

    return decorate


_njit = compile_with(error_model="numpy")
njit = _njit
"""Compile a kernel (cached on disk, NumPy's error model); the plain function without numba."""


# ----- shared helpers ------------------------------------------------------------------------


@_njit
def all_within(x, bound):
    """True if every entry of the 1-D array is finite and in (−bound, bound)."""
    for i in range(x.shape[0]):
        v = x[i]
        if not (-bound < v < bound):  # False for NaN too
            return False
    return True


@_njit
def copy_finite(a, b, a_out, b_out):
    """Copy a, b (same length) into a_out, b_out if all finite; False (nothing copied) if not."""
    for i in range(a.shape[0]):
        if not (math.isfinite(a[i]) and math.isfinite(b[i])):
            return False
    for i in range(a.shape[0]):
        a_out[i] = a[i]
        b_out[i] = b[i]
    return True


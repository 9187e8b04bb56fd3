"""The run loop's compiled arithmetic (`wbc.scenarios.compiled`) against its NumPy reference,
bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc import kernels
from wbc.scenarios.compiled import PAIRWISE_FROM, positive_sum
from wbc.scenarios.runner import _load

pytestmark = pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba not installed")


def test_positive_sum_matches_numpy_bit_for_bit() -> None:
    rng = np.random.default_rng(5)
    for n in range(PAIRWISE_FROM):
        for scale in (1e-3, 1.0, 40.0, 1e6):
            for _ in range(500):
                f = rng.standard_normal(n) * scale + 0.3 * scale
                ref = float(np.maximum(f, 0.0).sum())
                assert positive_sum(f) == ref and math.copysign(1, positive_sum(f)) == \
                    math.copysign(1, ref)
    for special in ([-0.0] * 4, [1.0, math.nan, 2.0, -1.0], [math.inf, -math.inf, 1.0, 0.0]):
        f = np.array(special)
        ref = float(np.maximum(f, 0.0).sum())
        out = positive_sum(f)
        assert (out == ref or (math.isnan(out) and math.isnan(ref)))
        assert math.copysign(1, out) == math.copysign(1, ref)


def test_load_takes_the_reference_where_the_kernel_differs() -> None:
    f = np.random.default_rng(1).standard_normal(3 * PAIRWISE_FROM) + 0.5
    assert _load(f, jit=True) == float(np.maximum(f, 0.0).sum())
    assert _load([1.0, -2.0, 3.0], jit=True) == 4.0
    assert math.isnan(_load(None, jit=True))
    f4 = np.array([1.5, -0.5, 2.25, 0.125])
    assert _load(f4, jit=True) == _load(f4) == 3.875

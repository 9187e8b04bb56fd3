"""Cost of one ZMP-regulator update, compiled (one numba call per tick) against the NumPy
reference path: median and p99 over 20 000 ticks of a standing sway with sensor noise.

    python experiments/regulator_cost.py
"""

from __future__ import annotations

import math
import time

import numpy as np
from _common import table

from wbc import kernels
from wbc.controller.zmp_regulation import PaperPD, VelocityDampingIntegral
from wbc.sensing import HOAP3_SENSOR_XY, ZmpEstimator

TICKS = 20_000


def inputs(encoder_noise: float) -> list:
    rng = np.random.default_rng(0)
    est = ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY)
    out = []
    for k in range(2000):
        t = k * 0.001
        com = np.array([0.004 * math.sin(5.6 * t), 0.002 * math.cos(t), 0.25])
        com += rng.normal(0.0, encoder_noise, 3)
        f = np.array([12.0, 12.0, 8.0, 8.0]) + rng.normal(0.0, 0.3, 4)
        out.append((est.update(f, f), com))
    return out


def cost(make, data: list, jit: bool) -> tuple[float, float]:
    reg = make()
    times = np.empty(TICKS)
    ctx = kernels.disabled() if not jit else None
    if ctx is not None:
        ctx.__enter__()
    try:
        for k in range(TICKS):
            zmp, com = data[k % len(data)]
            t0 = time.perf_counter_ns()
            reg.update(zmp, com, 0.001)
            times[k] = time.perf_counter_ns() - t0
    finally:
        if ctx is not None:
            ctx.__exit__(None, None, None)
    late = times[1000:] * 1e-3
    return float(np.median(late)), float(np.percentile(late, 99))


def main() -> None:
    cases = [("damping (default)", VelocityDampingIntegral, 0.0),
             ("damping (default), encoder noise 0.2 mm", VelocityDampingIntegral, 2e-4),
             ("damping, kd 0.1 + ki 5", lambda: VelocityDampingIntegral(kd=0.1, ki=5.0,
                                                                         ell_max=0.015), 0.0),
             ("paper PD", PaperPD, 0.0)]
    rows = []
    for name, make, noise in cases:
        data = inputs(noise)
        fast, numpy_ = cost(make, data, True), cost(make, data, False)
        rows.append([name, f"{fast[0]:.2f}", f"{fast[1]:.2f}", f"{numpy_[0]:.2f}",
                     f"{numpy_[1]:.2f}", f"{numpy_[0] / fast[0]:.1f}"])
    print(table(["regulator", "compiled median [µs]", "p99", "NumPy median [µs]", "p99",
                 "ratio"], rows))


if __name__ == "__main__":
    main()

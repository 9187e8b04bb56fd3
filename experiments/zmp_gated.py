"""Prototype (experiments only): a sustained-push detector in front of the damping
regulator's integral and ZMP-rate term, per axis, to keep the sustained force of
``ki 5, kd 0.1`` without the lean a short push builds. Nothing here is used by the library;
the variant that worked (level + hold + tau_off, x only) is now ``VelocityDampingIntegral``'s
``axes``/``gate_level``/``gate_hold``/``tau_off`` (docs/experiments.md, "Sustained-push gate");
this keeps the variants that did not (delay, gated rate term, extra x damping, a later clamp).

Extra gains (popped before ``VelocityDampingIntegral`` sees the rest, which gets ki = kd = 0):
``gki`` [1/s], ``gkd`` [s], ``gell`` [m], ``gtau`` [s] (leak while on), ``axes`` ([x, y] 0/1),
``level`` [m] and ``delay`` [s]: the integral integrates only once |ε| has stayed beyond
``level`` for ``delay`` (0: always); while off it bleeds off with ``toff`` [s];
``kd_gate``: the rate term is gated as well. Noise: both fade with the regulator's noise weight.

    python experiments/zmp_gated.py '{"gki": 5, "gkd": 0.1, "gell": 0.015, "axes": [1, 0]}' \
        [--short] [--sideways] [--noise]
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import wbc.controller.stack as stack_mod
from wbc.controller import zmp_regulation as zr
from wbc.sensing.filters import FilteredDerivative, LowPass

EXTRA = ("gell2", "t2", "hold", "kvx", "kvhp", "gki", "gkd", "gell", "gtau", "axes", "level",
         "delay", "toff", "kd_gate")


class Gated(zr.VelocityDampingIntegral):
    def __init__(self, gell2=0.0, t2=0.0, hold=0.0, kvx=0.0, kvhp=0.0, gki=0.0, gkd=0.0,
                 gell=0.015, gtau=5.0, axes=(1, 0), level=0.0, delay=0.0, toff=0.05,
                 kd_gate=False, dt=0.001, **kw):
        super().__init__(dt=dt, **kw)
        self.gki, self.gkd, self.gell, self.gtau = gki, gkd, gell, gtau
        self.axes = np.asarray(axes, float)
        self.level, self.delay, self.toff, self.kd_gate = level, delay, toff, kd_gate
        self.ell = np.zeros(2)
        self.timer = np.zeros(2)
        self.lp = LowPass(1.0, dt, 2)
        self.der = FilteredDerivative(5.0, dt, 2)
        self.total = np.zeros(2)
        self.hold = hold
        self.gell2, self.t2 = gell2, t2
        self.block = np.zeros(2)
        self.was_on = np.zeros(2, bool)
        self.kvx, self.kvhp = kvx, kvhp
        self.vlp = LowPass(kvhp, dt, 2) if kvhp > 0 else None

    def reset(self):
        super().reset()
        self.ell[:] = 0.0
        self.timer[:] = 0.0
        self.lp.reset()
        self.der.reset()

    def update(self, zmp, com, dt):
        super().update(zmp, com, dt)
        valid = zmp is not None and zmp.valid
        err = zmp.error if valid else np.zeros(2)
        w = self.noise_weight
        on = np.ones(2, bool)
        if self.level > 0.0 or self.delay > 0.0:
            beyond = valid & (np.abs(err) > self.level)
            self.timer = np.where(beyond, self.timer + dt, 0.0)
            on = self.timer > self.delay
            if self.hold > 0.0:
                self.block = np.where(self.was_on & ~on, self.hold, np.maximum(self.block - dt, 0.0))
                self.was_on = on
                on = on & (self.block <= 0.0)
        leak = np.where(on, dt / self.gtau, dt / self.toff)
        self.ell -= self.ell * leak
        if valid:
            self.ell += np.where(on, (1.0 - w) * self.gki * dt * err, 0.0)
        if self.gell2 > 0.0:
            cap = np.where(self.timer > self.t2, self.gell2, self.gell)
            np.clip(self.ell, -cap, cap, out=self.ell)
        else:
            np.clip(self.ell, -self.gell, self.gell, out=self.ell)
        rate = self.der.update(self.lp.update(err))
        kd = (1.0 - w) * self.gkd * (on if self.kd_gate else 1.0)
        np.multiply(self.axes, self.ell + kd * rate, out=self.total)
        self.output += self.total
        if self.kvx:
            s = self._state
            v = (1.0 - w) * s[10:12] + w * s[19:21]
            if self.vlp is not None:
                v = v - self.vlp.update(v)
            self.output[0] -= (1.0 - w) * self.kvx * v[0]
        return self.output


def _make(mode, dt=0.001, **gains):
    if mode == "damping" and any(k in gains for k in EXTRA):
        return Gated(dt=dt, **gains)
    return zr.make_regulator(mode, dt=dt, **gains)


stack_mod.make_regulator = _make

import zmp_sustained  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("gains", nargs="+")
    ap.add_argument("--short", action="store_true")
    ap.add_argument("--sideways", action="store_true")
    ap.add_argument("--noise", action="store_true")
    ap.add_argument("--no-sustained", action="store_true")
    ap.add_argument("--lo", type=float, default=5.0)
    ap.add_argument("--hi", type=float, default=11.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--label", default="gated")
    args = ap.parse_args()
    sets = [json.loads(g) for g in args.gains]
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    n = len(sets)
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(zmp_sustained.evaluate, sets, [args.short] * n,
                                [args.noise] * n, [args.lo] * n, [args.hi] * n,
                                ["damping"] * n, [args.sideways] * n,
                                [not args.no_sustained] * n))
    zmp_sustained.report(results, "zmp_sustained_" + args.label)


if __name__ == "__main__":
    main()

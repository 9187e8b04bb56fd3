"""Squatting: the CoM height follows ``z0 − A + A cos(2π f t)`` (`SquatReference`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wbc.controller.references import SquatReference
from wbc.scenarios.kind import ScenarioKind, param


@dataclass(frozen=True)
class SquatParams:
    """amplitude A [m]: the CoM goes 2 A down and back; frequency f [Hz]."""

    amplitude: float = param(0.03, "amplitude A: the CoM travels 2 A down and back "
                             "(0.03: 6 cm travel)", "m", 0.0, 0.1)
    frequency: float = param(0.25, "frequency", "Hz", 0.0, 5.0)


class Squat(ScenarioKind):
    """The CoM height oscillates; reports how periodic the joint motion became."""

    name = "squat"
    description = "squat"
    default_duration = 20.0
    Params = SquatParams

    def params(self, sc: Any) -> SquatParams:
        return SquatParams(sc.amplitude, sc.frequency)

    def scenario_fields(self, params: Any) -> dict[str, Any]:
        return {"amplitude": params.amplitude, "frequency": params.frequency}

    def start(self, loop: Any) -> None:
        p = self.params(loop.scenario)
        com = loop.ctrl.task("com")
        com.reference = SquatReference(com.desired, p.amplitude, p.frequency, t0=0.0)

    def metrics(self, sc: Any, log: Any) -> dict[str, Any]:
        period = 1.0 / sc.frequency if sc.frequency > 0 else 0.0
        return {"periodicity_rad": periodicity(log, period)}


def periodicity(log: Any, period: float) -> float | None:
    """max |q(t) − q(t − T)| over the last period: how periodic the joint motion became."""
    t = log.col("time")
    if period <= 0 or t.size < 3 or t[-1] < 2 * period:
        return None
    q = log.data[: log.n, 1 : 1 + sum(c.startswith("q_") for c in log.columns)]
    last = t >= t[-1] - period
    worst = 0.0
    for j in range(q.shape[1]):
        back = np.interp(t[last] - period, t, q[:, j])
        worst = max(worst, float(np.max(np.abs(q[last, j] - back))))
    return worst

"""The supervisor's compiled ticks (``wbc.controller.safety_tick``: `pre_tick`, `post_tick`;
``wbc.sensing.compiled.fall_check``) against the monitors' own code, their reference: the same
commands, the same packed state and the same fault log, bit for bit, tick after tick, with
faults that each monitor must catch (and does)."""

from __future__ import annotations

import numpy as np
import pytest

from wbc import kernels
from wbc.controller.fall import FallDetector
from wbc.controller.safety_tick import LAYOUT, offsets
from wbc.scenarios import Push, Scenario
from wbc.scenarios.loop import build_loop
from wbc.sensing.compiled import ENCODER_SLOTS, FALL_SLOTS
from wbc.sim.faults import parse_fault

#: `fall_check`'s inputs and outputs and `pre_tick`'s noise for the check (the reference path
#: has them as locals): not state
_FALL0 = offsets()[("fall", "_st")]
_SCRATCH = [_FALL0 + FALL_SLOTS.index(name)
            for name in ("rotate", "key_l", "key_r", "x", "y", "left", "right")]
_SCRATCH.append(offsets()[("encoders", "_st")] + ENCODER_SLOTS.index("worst"))

pytestmark = pytest.mark.skipif(not kernels.ENABLED, reason="the compiled path is off")


def _loops(scenario: Scenario, monkeypatch: pytest.MonkeyPatch):
    """Two identical loops: the compiled ticks, and the references only."""
    fused = build_loop(scenario)
    reference = build_loop(scenario)
    reference.supervisor._fused = False
    checks = reference.supervisor.fall
    monkeypatch.setattr(checks, "_check_compiled",
                        lambda kin, gyro, accel: checks._check_reference(kin, gyro, accel, None))
    return fused, reference


def _run(scenario: Scenario, monkeypatch: pytest.MonkeyPatch, seconds: float) -> list[str]:
    fused, reference = _loops(scenario, monkeypatch)
    calls = {"pre": 0, "post": 0}
    from wbc.controller import safety

    for name in calls:
        kernel = getattr(safety, f"{name}_tick")

        def counted(*args, _kernel=kernel, _name=name):
            code = _kernel(*args)
            calls[_name] += code != 0
            return code

        monkeypatch.setattr(safety, f"{name}_tick", counted)
    a, b = fused.supervisor, reference.supervisor
    for _ in range(round(seconds / fused.sim.dt)):
        np.testing.assert_array_equal(fused.tick(), reference.tick())
        state_a, state_b = a._S.copy(), b._S.copy()
        state_a[_SCRATCH] = state_b[_SCRATCH] = 0.0
        np.testing.assert_array_equal(state_a, state_b)  # every monitor's state, the clock's
        assert a.faults.to_list() == b.faults.to_list()
        assert a.safe_state == b.safe_state
        assert a.fall.com_outside == b.fall.com_outside or np.isnan(a.fall.com_outside)
        if a.safe_state is not None:
            break
    ticks = round(seconds / fused.sim.dt)
    assert calls["pre"] > ticks // 10 and calls["post"] > ticks // 10  # the compiled ticks ran
    return sorted({f["kind"] for f in a.faults.to_list()})


def test_quiet_stand_and_push_match_the_reference(monkeypatch: pytest.MonkeyPatch) -> None:
    kinds = _run(Scenario("stand", duration=3.0, push=Push(force=12.0, at=1.0)), monkeypatch, 2.5)
    assert kinds == []


@pytest.mark.parametrize("faults, expected", [
    (("force_stuck@0.3:side=right,channel=2", "encoder_spike@0.8", "tick_late@1.2"),
     ["encoder_spike", "force_stuck", "tick_late"]),
    (("encoder_noise@0.3", "control_delay@1.0:value=6"), ["control_delay", "encoder_noise"]),
    (("feet_swapped@0.3", "foot_dead@1.2:side=left"), ["foot_dead"]),
])
def test_faults_are_caught_as_by_the_reference(monkeypatch: pytest.MonkeyPatch, faults,
                                               expected) -> None:
    scenario = Scenario("stand", duration=2.0, faults=tuple(parse_fault(f) for f in faults))
    kinds = _run(scenario, monkeypatch, 2.0)
    assert set(expected) <= set(kinds)


def test_a_fall_and_a_limit_cycle_are_caught_as_by_the_reference(
        monkeypatch: pytest.MonkeyPatch) -> None:
    kinds = _run(Scenario("stand", duration=3.0, push=Push(force=60.0, at=0.5)), monkeypatch, 3.0)
    assert "fall_detected" in kinds
    kinds = _run(Scenario("squat", duration=4.0, amplitude=0.09), monkeypatch, 4.0)
    assert "limit_cycle" in kinds


def test_the_layout_packs_every_part_into_one_array() -> None:
    loop = build_loop(Scenario("stand", duration=0.1))
    sup = loop.supervisor
    for owner, name in LAYOUT:
        part = getattr(getattr(sup, owner) if owner else sup, name)
        assert part.base is sup._S or part.base is sup._S.base, (owner, name)
    # the monitors' vectors and slots are views into the packed state
    assert sup.encoders.accepted.base is sup._S.base or sup.encoders.accepted.base is sup._S
    assert sup.limit_cycle._ms.base is not None
    assert isinstance(sup.fall, FallDetector) and sup.fall.up == sup.fall._st[2:5].tolist()


def test_load_share_is_the_python_arithmetic() -> None:
    from wbc.controller.safety_tick import load_share

    def reference(c, pl, pr):
        c, pl, pr = c.tolist(), pl.tolist(), pr.tolist()
        dx, dy = pl[0] - pr[0], pl[1] - pr[1]
        n2 = dx * dx + dy * dy
        if n2 <= 0:
            return None
        s = ((c[0] - pr[0]) * dx + (c[1] - pr[1]) * dy) / n2
        return min(1.0, max(0.0, float(s)))

    rng = np.random.default_rng(8)
    for k in range(2000):
        c, pl, pr = (rng.standard_normal(3) * 10.0 ** rng.integers(-4, 2) for _ in range(3))
        if k % 97 == 0:
            pl = pr.copy()
        if k % 89 == 0:
            c[0] = np.nan
        share = load_share(c, pl, pr)
        assert (None if share < 0.0 else share) == reference(c, pl, pr)

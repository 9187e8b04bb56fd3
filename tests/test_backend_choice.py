"""The backend (compiled kernels or NumPy) is chosen once, when an object is built, and
``jit=False`` means NumPy everywhere: a controller built with it runs no compiled kernel at
all, not even in a regulator, a filter or a solver handed to it with the compiled path.
(That the two paths give the same commands is ``test_fast_path``'s part.)"""

from __future__ import annotations

import numpy as np
import pytest

from wbc import kernels
from wbc.bench import _forces
from wbc.controller import WholeBodyController, default_stack, paper_stack
from wbc.controller.zmp_regulation import DelayRobustDamping, PaperPD, make_regulator
from wbc.model import compiled as model_compiled
from wbc.sensing.filters import FilteredDerivative
from wbc.solver import RecursiveSolver
from wbc.solver import compiled as solver_compiled
from wbc.tasks import ComTask, FrameTask, JointLimitTask, RelativeFootPoseTask
from wbc.tasks import compiled as task_compiled

pytestmark = pytest.mark.skipif(
    not kernels.ENABLED, reason="compiled kernels off (numba missing or WBC_NO_JIT set)"
)


def _forbid_kernels(monkeypatch) -> list[str]:
    """Replace every compiled kernel the tick can reach by one that records its name and
    raises; returns the list of names called."""
    from wbc.controller import compiled as controller_compiled
    from wbc.sensing import compiled as sensing_compiled

    called: list[str] = []
    for module in (kernels, model_compiled, task_compiled, solver_compiled, controller_compiled,
                   sensing_compiled):
        for name, fn in list(vars(module).items()):
            if hasattr(fn, "py_func") and hasattr(fn, "signatures"):  # a numba dispatcher

                def forbidden(*args, _name=f"{module.__name__}.{name}", **kwargs):
                    called.append(_name)
                    raise AssertionError(f"{_name} ran on the NumPy path")

                monkeypatch.setattr(module, name, forbidden)
    return called


def _run(ctrl, robot, ticks=30):
    q = robot.posture()
    ctrl.reset(q)
    for k in range(ticks):
        q = ctrl.step(k * 0.001, q, _forces(robot, k)).copy()
    return q


@pytest.mark.parametrize("zmp", ["damping", "paper"])
@pytest.mark.parametrize("build", [paper_stack, default_stack], ids=["paper", "default"])
def test_stack_built_with_jit_false_runs_no_kernel(robot, monkeypatch, build, zmp):
    ctrl = build(robot, zmp=zmp, jit=False)
    ctrl.add_task(FrameTask("l_hand_tip", "position"))
    regulator = ctrl.task("com").regulator
    assert not (ctrl.jit or ctrl.kin.jit or ctrl.solver.jit or ctrl.zmp_estimator.jit
                or regulator.jit)
    called = _forbid_kernels(monkeypatch)
    q = _run(ctrl, robot)
    assert called == [] and np.isfinite(q).all()
    assert np.abs(regulator.output).max() > 0.0  # the regulator ran (on NumPy)


def test_controller_with_jit_false_switches_given_parts_to_numpy(robot, monkeypatch):
    """Parts built for the compiled path (the default while numba is on) and handed to a
    ``jit=False`` controller: the regulators (and the PD's filter) and the solver follow it."""
    damping, pd = DelayRobustDamping(), PaperPD()
    solver = RecursiveSolver(robot.n)
    assert damping.jit and pd.jit and pd._derivative.jit and solver.jit
    ctrl = WholeBodyController(
        robot, [RelativeFootPoseTask(), ComTask(regulator=damping), JointLimitTask(robot)],
        solver=solver, jit=False)
    assert not (damping.jit or solver.jit)
    with pytest.warns(UserWarning, match="shadowed"):  # add_task switches it too
        ctrl.add_task(ComTask(regulator=pd, name="com2"), index=2)
    assert not (pd.jit or pd._derivative.jit)
    called = _forbid_kernels(monkeypatch)
    _run(ctrl, robot)
    assert called == []


def test_backend_is_chosen_when_built():
    """An object built under ``kernels.disabled()`` stays on NumPy after it; one built
    outside stays compiled inside it (nothing reads the switch per call)."""
    with kernels.disabled():
        numpy_reg, numpy_fd = DelayRobustDamping(), FilteredDerivative(5.0, 0.001, 2)
        pd = make_regulator("paper")
    fast_reg, fast_fd = DelayRobustDamping(), FilteredDerivative(5.0, 0.001, 2)
    assert not (numpy_reg.jit or numpy_fd.jit or pd.jit) and fast_reg.jit and fast_fd.jit
    assert make_regulator("damping", jit=False).jit is False
    assert make_regulator("paper", jit=True, kp=-0.2).kp == -0.2


def test_fused_sag_and_limits_match_the_numpy_path(robot):
    """The default stack's tick ends in one compiled call (sag offsets, then the limits): the
    sag compensation's state and the command match the NumPy path's."""
    fast, ref = default_stack(robot), default_stack(robot, jit=False)
    for ctrl in (fast, ref):
        _run(ctrl, robot, ticks=40)
    a, b = fast.sag_compensation, ref.sag_compensation
    assert a.alpha == pytest.approx(b.alpha, abs=1e-12) and 0.0 < a.alpha < 1.0
    for x, y in ((a.offset, b.offset), (a.torque, b.torque), (a.cop_shift, b.cop_shift),
                 (fast.q_ref, ref.q_ref), (fast.info.dq, ref.info.dq)):
        np.testing.assert_allclose(x, y, atol=1e-10, rtol=0)
    assert fast.info.saturated == ref.info.saturated

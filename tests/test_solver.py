"""Tests of the damped pseudo-inverse and of Siciliano's recursive task-priority solver."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from wbc.exceptions import InvalidGain, InvalidReference, SolverError, WbcError
from wbc.solver import (
    DEFAULT_DAMPING,
    DEFAULT_THRESHOLD,
    RecursiveSolver,
    SolveResult,
    StackLevel,
    damped_gain,
    damped_pinv,
    max_gain,
    solve_in_range,
    solve_recursive,
)

N = 28
TOL = 1e-9
JIT = [pytest.param(True, id="compiled"), pytest.param(False, id="numpy")]


def random_stack(
    rng: np.random.Generator,
    n_levels: int,
    *,
    max_total_rows: int | None = None,
    identity_last: bool = False,
    rank_deficient: bool = False,
    near_singular: bool = False,
    n: int = N,
) -> list[StackLevel]:
    """Random stack of task levels (rows 2-6 each), optionally with rank-deficient Jacobians
    or with one singular value of each Jacobian inside the damping zone (0, ε)."""
    levels: list[StackLevel] = []
    total = 0
    for k in range(n_levels):
        m = int(rng.integers(2, 7))
        if max_total_rows is not None:  # leave at least 2 rows for each level still to come
            m = min(m, max_total_rows - total - 2 * (n_levels - 1 - k))
        J = rng.normal(size=(m, n))
        if near_singular:
            U, sv, Vt = np.linalg.svd(J, full_matrices=False)
            sv[-1] = DEFAULT_THRESHOLD * rng.uniform(0.05, 0.95)
            J = (U * sv) @ Vt
        if rank_deficient and m >= 2:
            choice = int(rng.integers(0, 3))
            if choice == 0:
                J[-1] = J[0]
            elif choice == 1:
                J[-1] = 0.3 * J[0] - 2.0 * J[1]
            elif levels:
                prev = levels[int(rng.integers(0, len(levels)))].jacobian
                J[0] = prev[0] + 0.5 * prev[-1]
        levels.append(StackLevel(J, rng.normal(size=m)))
        total += m
    if identity_last:
        levels.append(StackLevel(None, rng.normal(size=n)))
    return levels


def matrix_with_singular_values(
    rng: np.random.Generator, sigmas: np.ndarray, n: int = N
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J = U diag(σ) Vᵀ with random orthonormal U (m×m) and V (n×m)."""
    m = len(sigmas)
    U = np.linalg.qr(rng.normal(size=(m, m)))[0]
    V = np.linalg.qr(rng.normal(size=(n, m)))[0]
    return U @ np.diag(sigmas) @ V.T, U, V


def min_projected_sigma(levels: list[StackLevel], result: SolveResult) -> float:
    """Smallest singular value of any J̃_k = J_k P_{k-1} of a solved stack."""
    assert result.projectors is not None
    P_prev = np.eye(N)
    smallest = math.inf
    for level, P in zip(levels, result.projectors, strict=True):
        if level.jacobian is not None:
            sv = np.linalg.svd(level.jacobian @ P_prev, compute_uv=False)
            smallest = min(smallest, float(sv.min()))
        P_prev = P
    return smallest


# --------------------------------------------------------------------------- pseudo-inverse


@pytest.mark.parametrize("m", [1, 2, 3, 6])
def test_damped_pinv_equals_pinv_when_well_conditioned(m: int) -> None:
    rng = np.random.default_rng(m)
    J = rng.normal(size=(m, N))
    assert np.linalg.svd(J, compute_uv=False).min() > 10 * DEFAULT_THRESHOLD
    np.testing.assert_allclose(damped_pinv(J), np.linalg.pinv(J), atol=1e-12)


def test_damped_pinv_undamped_rank_deficient_equals_pinv() -> None:
    rng = np.random.default_rng(1)
    J = rng.normal(size=(6, N))
    J[4] = J[0] - J[1]
    J[5] = 0.0
    Jp = damped_pinv(J, damping=0.0)
    np.testing.assert_allclose(Jp, np.linalg.pinv(J), atol=1e-10)
    np.testing.assert_allclose(J @ Jp @ J, J, atol=1e-10)
    np.testing.assert_allclose(Jp @ J @ Jp, Jp, atol=1e-10)


def test_damped_pinv_per_singular_value_gains() -> None:
    """J⁺ u_i = g(σ_i) v_i: only the near-singular directions are damped."""
    rng = np.random.default_rng(2)
    sigmas = np.array([1.5, 0.3, 0.05, 0.03, 0.01, 0.0])
    J, U, V = matrix_with_singular_values(rng, sigmas)
    Jp = damped_pinv(J)
    gains = damped_gain(sigmas)
    np.testing.assert_allclose(Jp @ U, V * gains, atol=1e-9)
    # exact above the threshold, strictly damped below, zero at σ = 0
    np.testing.assert_allclose(gains[:3], 1.0 / sigmas[:3], rtol=1e-12)
    assert np.all(gains[3:5] < 1.0 / sigmas[3:5])
    assert gains[5] == 0.0


def test_max_gain_closed_form() -> None:
    """sup g = 1/(2λ√(1−r²)) for r = λ/ε < 1/√2, else 1/ε; checked on a fine σ grid."""
    sig = np.linspace(0.0, 0.2, 400_001)
    for lam, eps in [(0.02, 0.04), (0.01, 0.02), (0.005, 0.05), (0.03, 0.04), (0.05, 0.04)]:
        g = damped_gain(sig, lam, eps)
        r = lam / eps
        expected = 1 / (2 * lam * math.sqrt(1 - r * r)) if r * r < 0.5 else 1 / eps
        assert max_gain(lam, eps) == pytest.approx(expected, rel=1e-12)
        assert g.max() == pytest.approx(expected, rel=1e-6)
        assert g.max() <= expected * (1 + 1e-12)
    assert max_gain(0.0, 0.04) == math.inf
    assert max_gain(DEFAULT_DAMPING, DEFAULT_THRESHOLD) == pytest.approx(28.8675, rel=1e-4)


@pytest.mark.parametrize("sigma_min", [1e-2, 1e-4, 1e-7, 1e-12, 0.0])
def test_damped_pinv_bounded_near_singularity(sigma_min: float) -> None:
    """‖J⁺e‖ ≤ max_gain·‖e‖ whatever σ_min, while the plain pseudo-inverse grows as 1/σ_min."""
    rng = np.random.default_rng(3)
    sigmas = np.array([0.8, 0.4, 0.2, 0.1, 0.06, sigma_min])
    J, U, _ = matrix_with_singular_values(rng, sigmas)
    bound = max_gain(DEFAULT_DAMPING, DEFAULT_THRESHOLD)
    Jp = damped_pinv(J)
    assert np.linalg.norm(Jp, 2) <= bound * (1 + 1e-9)
    for _ in range(20):
        e = rng.normal(size=6)
        assert np.linalg.norm(Jp @ e) <= bound * np.linalg.norm(e) * (1 + 1e-9)
    e_bad = U[:, -1]  # the error along the vanishing direction
    assert np.linalg.norm(Jp @ e_bad) <= bound
    if 0.0 < sigma_min <= 1e-4:
        plain = np.linalg.norm(np.linalg.pinv(J, rcond=1e-15) @ e_bad)
        assert plain == pytest.approx(1 / sigma_min, rel=1e-3)
        assert plain > 100 * bound


def test_damped_pinv_bound_is_attained() -> None:
    lam, eps = DEFAULT_DAMPING, DEFAULT_THRESHOLD
    r = lam / eps
    sigma_star = lam / math.sqrt(1 - r * r)
    J, U, _ = matrix_with_singular_values(np.random.default_rng(4), np.array([0.5, sigma_star]))
    assert np.linalg.norm(damped_pinv(J) @ U[:, 1]) == pytest.approx(max_gain(lam, eps), rel=1e-8)


def test_damped_pinv_continuous_across_threshold() -> None:
    rng = np.random.default_rng(5)
    _, U, V = matrix_with_singular_values(rng, np.ones(4))
    eps = DEFAULT_THRESHOLD
    previous = None
    jumps = []
    for s in eps * (1 + np.linspace(-1e-3, 1e-3, 201)):
        J = U @ np.diag([1.0, 0.5, 0.2, s]) @ V.T
        Jp = damped_pinv(J)
        if previous is not None:
            jumps.append(np.abs(Jp - previous).max())
        previous = Jp
    # step 1e-5·ε in σ: a continuous g changes by O(g'·δσ) ≈ 1e-3; a jump would be ≥ 0.1
    assert max(jumps) < 5e-3
    below = damped_gain(eps * (1 - 1e-9))
    above = damped_gain(eps * (1 + 1e-9))
    assert float(below) == pytest.approx(1 / eps, rel=1e-6)
    assert float(above) == pytest.approx(1 / eps, rel=1e-6)


def test_damped_pinv_scale_invariance_for_extreme_values() -> None:
    """Huge or tiny J is scaled internally: no overflow in J Jᵀ."""
    rng = np.random.default_rng(6)
    J = rng.normal(size=(4, N))
    big = damped_pinv(J * 1e200, damping=0.0)
    np.testing.assert_allclose(big * 1e200, np.linalg.pinv(J), rtol=1e-9, atol=1e-12)
    assert np.all(damped_pinv(J * 1e-200) == 0.0)  # below rank_tol: treated as zero


@pytest.mark.parametrize("scale", [1.0, 1e200, 1e-120])
def test_pinv_pair_damped_and_exact(scale: float) -> None:
    """The solver's pair from one decomposition: the damped pseudo-inverse (the step) and the
    exact, rank-thresholded one (the projector: J^†J idempotent even for a damped J)."""
    from wbc.solver.pseudoinverse import _pinv_pair_t

    rng = np.random.default_rng(7)
    sigmas = np.array([0.9, 0.2, 0.03, 0.004, 0.0])
    J = matrix_with_singular_values(rng, sigmas)[0] * scale
    tol = 1e-10 * float(np.abs(J).max())
    damped_t, exact_t = _pinv_pair_t(J, float(np.abs(J).max()), DEFAULT_DAMPING * scale,
                                     DEFAULT_THRESHOLD * scale, tol)
    np.testing.assert_allclose(damped_t.T, damped_pinv(J, DEFAULT_DAMPING * scale,
                                                       DEFAULT_THRESHOLD * scale, tol),
                               rtol=1e-12, atol=1e-12 / scale)
    np.testing.assert_allclose(exact_t.T, damped_pinv(J, 0.0, 0.0, tol), rtol=1e-12,
                               atol=1e-12 / scale)
    np.testing.assert_allclose(exact_t.T * scale, np.linalg.pinv(J / scale, rcond=1e-10),
                               rtol=1e-7, atol=1e-9)
    P = exact_t.T @ J
    np.testing.assert_allclose(P @ P, P, atol=1e-10)
    assert np.trace(P) == pytest.approx(4.0, abs=1e-9)
    assert np.trace(damped_t.T @ J) < 3.5  # the damped one removes the weak directions partly
    J_reg = rng.normal(size=(3, N)) * scale  # nothing damped: one array for both
    a, b = _pinv_pair_t(J_reg, float(np.abs(J_reg).max()), DEFAULT_DAMPING * scale,
                        DEFAULT_THRESHOLD * scale, 1e-10 * float(np.abs(J_reg).max()))
    assert a is b


def test_damped_pinv_bad_input() -> None:
    J = np.ones((2, 3))
    with pytest.raises(InvalidGain, match="damping"):
        damped_pinv(J, damping=-0.1)
    with pytest.raises(InvalidGain, match="threshold"):
        damped_pinv(J, threshold=math.nan)
    with pytest.raises(InvalidReference, match="NaN or inf"):
        damped_pinv(np.array([[1.0, math.inf]]))
    with pytest.raises(InvalidReference, match="2-D"):
        damped_pinv(np.ones(3))
    assert damped_pinv(np.zeros((0, 5))).shape == (5, 0)


# --------------------------------------------------------------------------- solver properties


@pytest.mark.parametrize("seed", range(10))
def test_priority_preserved(seed: int) -> None:
    """J_i Δq_k = J_i Δq_i for every i < k (regular stacks: no damping active)."""
    rng = np.random.default_rng(seed)
    levels = random_stack(rng, int(rng.integers(2, 6)), max_total_rows=20)
    res = solve_recursive(levels, N, return_projectors=True)
    assert min_projected_sigma(levels, res) > 2 * DEFAULT_THRESHOLD  # damping inactive
    for k in range(1, len(levels)):
        for i in range(k):
            J_i = levels[i].jacobian
            np.testing.assert_allclose(J_i @ res.dq_levels[k], J_i @ res.dq_levels[i], atol=TOL)
    # the highest task is met exactly
    np.testing.assert_allclose(levels[0].jacobian @ res.dq, levels[0].error, atol=TOL)


@pytest.mark.parametrize("seed", range(5))
def test_priority_preserved_when_lower_task_is_singular(seed: int) -> None:
    """A damped, rank-deficient lower task still cannot disturb a regular higher one."""
    rng = np.random.default_rng(100 + seed)
    J1 = rng.normal(size=(6, N))
    J2 = rng.normal(size=(5, N))
    J2[0] = J1[2]  # fully inside the higher task
    J2[1] = J2[2] + 1e-3 * J1[0]  # nearly dependent after projection: damped
    J3 = rng.normal(size=(3, N))
    J3[2] = J3[1]
    levels = [
        StackLevel(J1, rng.normal(size=6)),
        StackLevel(J2, rng.normal(size=5)),
        StackLevel(J3, rng.normal(size=3)),
        StackLevel(None, rng.normal(size=N)),
    ]
    res = solve_recursive(levels, N)
    for k in range(1, 4):
        np.testing.assert_allclose(J1 @ res.dq_levels[k], levels[0].error, atol=TOL)


@pytest.mark.parametrize("seed", range(5))
def test_projectors_symmetric_idempotent_and_annihilate(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    levels = random_stack(rng, int(rng.integers(2, 6)), max_total_rows=20)
    res = solve_recursive(levels, N, return_projectors=True)
    assert res.projectors is not None
    assert min_projected_sigma(levels, res) > 2 * DEFAULT_THRESHOLD
    rows = 0
    for k, P in enumerate(res.projectors):
        rows += levels[k].jacobian.shape[0]
        np.testing.assert_allclose(P, P.T, atol=TOL)
        np.testing.assert_allclose(P @ P, P, atol=TOL)
        assert np.trace(P) == pytest.approx(N - rows, abs=1e-9)
        for i in range(k + 1):
            np.testing.assert_allclose(levels[i].jacobian @ P, 0.0, atol=TOL)


SIGMA_PATTERNS = {
    "one_damped": [1.0, 0.5, 0.02],
    "at_threshold": [0.3, DEFAULT_THRESHOLD, DEFAULT_THRESHOLD * (1 - 1e-9)],
    "all_damped": [0.035, 0.02, 0.005],
    "near_singular": [0.8, 0.1, 1e-6],
    "below_rank_tol": [0.8, 0.03, 1e-12],
    "hoap3_com": [0.34, 0.29, 0.034],
}


@pytest.mark.parametrize("pattern", list(SIGMA_PATTERNS), ids=list(SIGMA_PATTERNS))
@pytest.mark.parametrize("seed", range(3))
def test_projectors_exact_in_the_damping_zone(pattern: str, seed: int) -> None:
    """Whatever the singular values of the levels (damped, at ε, near or below the rank
    threshold), every P_k is an orthogonal projector: symmetric, idempotent, J_i P_k = 0 for
    i ≤ k (up to the directions at or below the rank threshold, left in P_k), trace = n − rank."""
    rng = np.random.default_rng(1000 + seed)
    J1 = matrix_with_singular_values(rng, np.array(SIGMA_PATTERNS[pattern]))[0]
    levels = [StackLevel(J1, rng.normal(size=3))]
    levels += random_stack(rng, 2, near_singular=True, rank_deficient=bool(seed % 2))
    levels.append(StackLevel(rng.normal(size=(4, N)), rng.normal(size=4)))
    levels.append(StackLevel(None, rng.normal(size=N)))
    res = solve_recursive(levels, N, return_projectors=True)
    assert res.projectors is not None
    for k, P in enumerate(res.projectors[:-1]):
        np.testing.assert_allclose(P, P.T, atol=TOL)
        np.testing.assert_allclose(P @ P, P, atol=TOL)
        J_all = np.vstack([lv.jacobian for lv in levels[: k + 1]])
        sv = np.linalg.svd(J_all, compute_uv=False)
        rank = int((sv > 1e-9).sum())
        assert np.trace(P) == pytest.approx(N - rank, abs=1e-8)
        eig = np.linalg.eigvalsh(P)
        assert np.all((np.abs(eig) < 1e-9) | (np.abs(eig - 1) < 1e-9))
        for i in range(k + 1):
            np.testing.assert_allclose(levels[i].jacobian @ P, 0.0, atol=TOL)


def _damped_projector_solve(levels: list[StackLevel]) -> np.ndarray:
    """The old recursion (P_k built with the damped pseudo-inverse): the defect, for contrast."""
    P, dq = np.eye(N), np.zeros(N)
    for J, e in levels:
        if J is None:
            dq = dq + P @ (e - dq)
            continue
        Jt_pinv = damped_pinv(J @ P)
        dq = dq + Jt_pinv @ (e - J @ dq)
        P = P - Jt_pinv @ J @ P
    return dq


@pytest.mark.parametrize("jit", [*JIT, pytest.param(None, id="reference")])
@pytest.mark.parametrize("seed", range(5))
def test_lower_task_cannot_change_a_damped_higher_task(seed: int, jit: bool | None) -> None:
    """A higher task with a direction in the damping zone (σ = 0.02 < ε): lower regular tasks
    (own Jacobians, 6 and 4 rows) and the identity level leave J_1 Δq unchanged to first order,
    in the damped direction too; the damped direction gets exactly g(σ)·σ of its error. With
    the old damped projector the lower tasks moved it by O(1) of its error."""
    rng = np.random.default_rng(1100 + seed)
    sigmas = np.array([1.0, 0.3, 0.02])
    J1, U, _ = matrix_with_singular_values(rng, sigmas)
    e1 = rng.normal(size=3)
    levels = [
        StackLevel(J1, e1),
        StackLevel(rng.normal(size=(6, N)), 10 * rng.normal(size=6)),
        StackLevel(rng.normal(size=(4, N)), 10 * rng.normal(size=4)),
        StackLevel(None, rng.normal(size=N)),
    ]
    u = U[:, -1]  # the damped direction, in task space
    target = float(damped_gain(0.02) * 0.02) * (u @ e1)  # what the damped level itself gives
    res = solve_recursive(levels, N)
    for k in range(len(levels)):
        np.testing.assert_allclose(J1 @ res.dq_levels[k], J1 @ res.dq_levels[0], atol=TOL)
    assert u @ J1 @ res.dq_levels[0] == pytest.approx(target, abs=TOL)
    np.testing.assert_allclose(J1 @ res.dq, e1 - (u @ e1 - target) * u, atol=TOL)
    if jit is not None:
        dq = RecursiveSolver(N, jit=jit).solve(levels)
        np.testing.assert_allclose(dq, res.dq, atol=1e-10, rtol=0)
        assert u @ J1 @ dq == pytest.approx(target, abs=TOL)
    old = _damped_projector_solve(levels)
    assert abs(u @ J1 @ old - target) > 0.05 * abs(u @ e1)  # the defect this guards against


@pytest.mark.parametrize("sigma_min", [DEFAULT_THRESHOLD, 0.02, 1e-3, 1e-6, 1e-12, 0.0])
def test_step_bounded_when_a_higher_task_goes_singular(sigma_min: float) -> None:
    """Driving the highest task through a singularity (σ_min from ε to 0): each level's step
    stays within max_gain·‖e_k − J_k Δq_{k−1}‖ (the damped pseudo-inverse still makes the step),
    the identity level's within ‖e − Δq‖ (‖P‖ ≤ 1), so Δq stays bounded whatever σ_min; the
    plain pseudo-inverse would ask for ‖e‖/σ_min."""
    rng = np.random.default_rng(1200)
    bound = max_gain(DEFAULT_DAMPING, DEFAULT_THRESHOLD)
    J1 = matrix_with_singular_values(rng, np.array([0.3, 0.1, sigma_min]))[0]
    J2 = rng.normal(size=(6, N)) * 0.1
    J2[0] = J1[2] + 1e-3 * rng.normal(size=N)  # nearly inside the higher task: damped too
    levels = [
        StackLevel(J1, 0.01 * rng.normal(size=3)),
        StackLevel(J2, 0.01 * rng.normal(size=6)),
        StackLevel(0.1 * rng.normal(size=(3, N)), 0.01 * rng.normal(size=3)),
        StackLevel(None, 0.01 * rng.normal(size=N)),
    ]
    res = solve_recursive(levels, N)
    prev = np.zeros(N)
    total = 0.0
    for (J, e), dq in zip(levels, res.dq_levels, strict=True):
        step = np.linalg.norm(dq - prev)
        r = np.linalg.norm(e - (prev if J is None else J @ prev))
        limit = r if J is None else bound * r
        assert step <= limit * (1 + 1e-9) + 1e-15
        total += limit
        prev = dq
    assert np.linalg.norm(res.dq) <= total
    assert np.linalg.norm(res.dq) < 3.0  # rad, for errors of ≈ 1 cm
    for jit in (True, False):
        np.testing.assert_allclose(RecursiveSolver(N, jit=jit).solve(levels), res.dq,
                                   atol=1e-10, rtol=0)


def test_conflicting_identical_tasks() -> None:
    """Same rows, different targets: the higher task wins, the lower one gets nothing."""
    rng = np.random.default_rng(7)
    J = rng.normal(size=(3, N))
    e1, e2 = rng.normal(size=3), rng.normal(size=3)
    res = solve_recursive([StackLevel(J, e1), StackLevel(J.copy(), e2)], N)
    np.testing.assert_allclose(J @ res.dq, e1, atol=TOL)
    np.testing.assert_allclose(res.dq, res.dq_levels[0], atol=TOL)
    np.testing.assert_allclose(res.residuals[1], e2 - e1, atol=TOL)


@pytest.mark.parametrize("seed", range(5))
def test_conflicting_tasks_lower_gets_its_projection(seed: int) -> None:
    """Partly conflicting lower task: its shared rows keep the higher target, its other rows are
    met, and its change is the projection of its residual onto range(J̃_2)."""
    rng = np.random.default_rng(300 + seed)
    J1 = rng.normal(size=(4, N))
    B = rng.normal(size=(3, N))
    J2 = np.vstack([J1[:2], B])
    e1, e2 = rng.normal(size=4), rng.normal(size=5)
    res = solve_recursive([StackLevel(J1, e1), StackLevel(J2, e2)], N, return_projectors=True)
    dq1, dq2 = res.dq_levels
    np.testing.assert_allclose(J1 @ dq2, e1, atol=TOL)
    np.testing.assert_allclose(J2[:2] @ dq2, e1[:2], atol=TOL)  # not e2[:2]
    np.testing.assert_allclose(B @ dq2, e2[2:], atol=TOL)
    assert np.abs(J2[:2] @ dq2 - e2[:2]).min() > 1e-3
    Jt = J2 @ res.projectors[0]
    r = e2 - J2 @ dq1
    np.testing.assert_allclose(J2 @ (dq2 - dq1), Jt @ np.linalg.pinv(Jt, rcond=1e-10) @ r,
                               atol=TOL)
    # the lower task's change is the least-norm one: it lies in the row space of J̃_2
    np.testing.assert_allclose(res.projectors[0] @ (dq2 - dq1), dq2 - dq1, atol=TOL)


@pytest.mark.parametrize("seed", range(8))
def test_compatible_tasks_all_met(seed: int) -> None:
    rng = np.random.default_rng(400 + seed)
    levels = random_stack(rng, int(rng.integers(2, 6)), max_total_rows=22)
    J = np.vstack([lv.jacobian for lv in levels])
    assert np.linalg.matrix_rank(J) == J.shape[0]
    res = solve_recursive(levels, N)
    for lv, r in zip(levels, res.residuals, strict=True):
        np.testing.assert_allclose(lv.jacobian @ res.dq, lv.error, atol=TOL)
        np.testing.assert_allclose(r, 0.0, atol=TOL)
    assert max(res.residual_norms) < TOL


def test_compatible_redundant_tasks_all_met() -> None:
    """Rows shared between levels but consistent targets (e_i = J_i q*): all met."""
    rng = np.random.default_rng(8)
    J1 = rng.normal(size=(6, N))
    J2 = np.vstack([J1[1] + J1[3], rng.normal(size=(2, N))])
    J3 = np.vstack([J2[1], rng.normal(size=(2, N))])
    q_star = rng.normal(size=N)
    levels = [StackLevel(J, J @ q_star) for J in (J1, J2, J3)]
    res = solve_recursive(levels, N)
    for lv in levels:
        np.testing.assert_allclose(lv.jacobian @ res.dq, lv.error, atol=TOL)


def test_identity_level_alone() -> None:
    e = np.random.default_rng(9).normal(size=N)
    res = solve_recursive([StackLevel(None, e)], N)
    np.testing.assert_allclose(res.dq, e, atol=1e-15)
    np.testing.assert_allclose(RecursiveSolver(N).solve([StackLevel(None, e)]), e, atol=1e-15)


def test_identity_level_after_tasks() -> None:
    rng = np.random.default_rng(10)
    J1 = rng.normal(size=(6, N))
    J2 = rng.normal(size=(3, N))
    e1, e2, e3 = rng.normal(size=6), rng.normal(size=3), rng.normal(size=N)
    res = solve_recursive([StackLevel(J1, e1), StackLevel(None, e3)], N, return_projectors=True)
    P1 = np.eye(N) - np.linalg.pinv(J1) @ J1
    np.testing.assert_allclose(res.dq, res.dq_levels[0] + P1 @ e3, atol=TOL)
    np.testing.assert_allclose(J1 @ res.dq, e1, atol=TOL)
    np.testing.assert_allclose(res.projectors[-1], 0.0)
    np.testing.assert_allclose(res.residual_norms[-1], np.linalg.norm(e3 - res.dq))
    # after two tasks: Δq3 = Δq2 + P2 e3 and both tasks are still met
    res3 = solve_recursive([StackLevel(J1, e1), StackLevel(J2, e2), StackLevel(None, e3)], N,
                           return_projectors=True)
    P2 = res3.projectors[1]
    np.testing.assert_allclose(res3.dq, res3.dq_levels[1] + P2 @ e3, atol=TOL)
    np.testing.assert_allclose(J1 @ res3.dq, e1, atol=TOL)
    np.testing.assert_allclose(J2 @ res3.dq, e2, atol=TOL)
    # the joint-space task is met as far as the null space allows: its residual lies in the
    # row space of the tasks, i.e. P2 (e3 − Δq) = 0
    np.testing.assert_allclose(P2 @ res3.residuals[-1], 0.0, atol=TOL)


@pytest.mark.parametrize("seed", range(5))
def test_reference_follows_the_recursion_when_damped(seed: int) -> None:
    """Step by step, with damping active: Δq_k steps with the damped pseudo-inverse, P_k is
    built with the exact one (Chiaverini), and the identity level follows method.md,
    P_{k-1}(e − Δq_{k-1}) included."""
    rng = np.random.default_rng(700 + seed)
    levels = random_stack(rng, 3, near_singular=True, identity_last=True)
    res = solve_recursive(levels, N, return_projectors=True)
    P = np.eye(N)
    dq = np.zeros(N)
    for k, (J, e) in enumerate(levels):
        if J is None:
            dq = dq + P @ (e - dq)
        else:
            Jt = J @ P
            Jt_pinv = damped_pinv(Jt)
            Jt_exact = np.linalg.pinv(Jt, rcond=1e-10)
            assert np.abs(Jt_pinv - Jt_exact).max() > 1e-3  # damping is active at this level
            dq = dq + Jt_pinv @ (e - J @ dq)
            P = P - Jt_exact @ Jt
            np.testing.assert_allclose(res.projectors[k], P, atol=1e-10)
            np.testing.assert_allclose(P @ P, P, atol=1e-10)  # exact even though damped
        np.testing.assert_allclose(res.dq_levels[k], dq, atol=1e-10)
    np.testing.assert_allclose(RecursiveSolver(N).solve(levels), res.dq,
                               atol=1e-8 * max(1.0, np.abs(res.dq).max()), rtol=0)


def test_result_structure() -> None:
    levels = random_stack(np.random.default_rng(11), 3, identity_last=True)
    res = solve_recursive(levels, N)
    assert res.projectors is None
    assert len(res.dq_levels) == len(res.residuals) == len(res.residual_norms) == 4
    np.testing.assert_array_equal(res.dq, res.dq_levels[-1])
    assert res.residuals[-1].shape == (N,)
    for lv, r in zip(levels[:-1], res.residuals, strict=False):
        np.testing.assert_allclose(r, lv.error - lv.jacobian @ res.dq)


# --------------------------------------------------------------------------- fast solver


@pytest.mark.parametrize("jit", JIT)
@pytest.mark.parametrize("seed", range(40))
def test_fast_solver_matches_reference(seed: int, jit: bool) -> None:
    """Random stacks (2-5 levels, rows 2-6, n = 28), full rank or rank-deficient: 1e-10, on
    the compiled path (``jit=True``: one call for up to 4 task levels, one per level beyond)
    and on the NumPy path."""
    rng = np.random.default_rng(500 + seed)
    levels = random_stack(
        rng,
        int(rng.integers(2, 6)),
        identity_last=bool(seed % 2),
        rank_deficient=seed % 4 != 0,
    )
    ref = solve_recursive(levels, N).dq
    fast = RecursiveSolver(N, jit=jit).solve(levels)
    np.testing.assert_allclose(fast, ref, atol=1e-10, rtol=0)


@pytest.mark.parametrize("jit", JIT)
@pytest.mark.parametrize("seed", range(20))
def test_fast_solver_matches_reference_in_damping_zone(seed: int, jit: bool) -> None:
    """Every Jacobian has a singular value in (0, ε): agreement to 1e-8 relative to
    max(1, ‖Δq‖∞). 1e-10 is not to be had here: an error δ in Δq_{k-1} comes out of level k as
    J̃_k⁺ J_k δ, up to ‖J̃⁺‖‖J‖ ≈ 29·7 ≈ 200 times larger, so the round-off of the two product
    orders (≈ 1e-14) grows to ≈ 1e-9 over 5 levels (measured worst over 1000 stacks per depth,
    exact projectors: 5e-11, 1e-10, 2.5e-10, 2.5e-10 relative for 2-5 levels; 3e-13 absolute for
    the stacks of the test above, where damping is inactive)."""
    rng = np.random.default_rng(800 + seed)
    levels = random_stack(
        rng,
        int(rng.integers(2, 6)),
        identity_last=bool(seed % 2),
        rank_deficient=seed % 3 != 0,
        near_singular=True,
    )
    ref = solve_recursive(levels, N).dq
    fast = RecursiveSolver(N, jit=jit).solve(levels)
    np.testing.assert_allclose(fast, ref, atol=1e-8 * max(1.0, np.abs(ref).max()), rtol=0)


@pytest.mark.parametrize("jit", JIT)
@pytest.mark.parametrize("damping, threshold", [(0.0, 0.0), (0.02, 0.04), (0.5, 1.0), (0.1, 0.0)])
def test_fast_solver_matches_reference_with_other_damping(
    damping: float, threshold: float, jit: bool
) -> None:
    rng = np.random.default_rng(600)
    solver = RecursiveSolver(N, damping=damping, threshold=threshold, jit=jit)
    for _ in range(10):
        levels = random_stack(rng, int(rng.integers(2, 6)), identity_last=True)
        ref = solve_recursive(levels, N, damping=damping, threshold=threshold).dq
        np.testing.assert_allclose(solver.solve(levels), ref, atol=1e-10, rtol=0)


@pytest.mark.parametrize("jit", JIT)
def test_fast_solver_matches_reference_with_damped_single_rows(jit: bool) -> None:
    """One-row levels inside the damping zone (‖row‖ = σ < ε), between regular ones: the
    compiled path's damped step and exact projector for m = 1, 1e-10."""
    rng = np.random.default_rng(16)
    solver = RecursiveSolver(N, max_rows=2, jit=jit)
    for _ in range(6):
        levels = []
        for m in (1, 4, 1, 1, 3):
            J = rng.normal(size=(m, N))
            if m == 1:
                J *= rng.uniform(0.002, 0.035) / np.linalg.norm(J)
            levels.append(StackLevel(J, 0.01 * rng.normal(size=m)))
        levels.append(StackLevel(None, 0.01 * rng.normal(size=N)))
        ref = solve_recursive(levels, N, return_projectors=True)
        np.testing.assert_allclose(solver.solve(levels), ref.dq, atol=1e-10, rtol=0)
        P = ref.projectors[-2]
        np.testing.assert_allclose(P @ P, P, atol=1e-10)


@pytest.mark.parametrize("jit", JIT)
def test_fast_solver_hoap3_shaped_and_reused(jit: bool) -> None:
    """6×28, 3×28, identity: the paper's stack; one solver reused, buffers grown on demand."""
    rng = np.random.default_rng(12)
    solver = RecursiveSolver(N, max_rows=4, jit=jit)
    for _ in range(5):
        levels = [
            StackLevel(rng.normal(size=(6, N)), rng.normal(size=6)),
            StackLevel(rng.normal(size=(3, N)), rng.normal(size=3)),
            StackLevel(None, rng.normal(size=N)),
        ]
        out = solver.solve(levels)
        np.testing.assert_allclose(out, solve_recursive(levels, N).dq, atol=1e-10, rtol=0)
        out[:] = 0.0  # the returned array is the caller's: the next solve is unaffected
    # more task rows than joints: later levels are fully damped/zeroed, still equal
    levels = random_stack(rng, 5, identity_last=True, n=10)
    np.testing.assert_allclose(RecursiveSolver(10, jit=jit).solve(levels),
                               solve_recursive(levels, 10).dq, atol=1e-10, rtol=0)


@pytest.mark.parametrize("jit", JIT)
@pytest.mark.parametrize("depth", [1, 2, 3, 4, 5, 7])
def test_fast_solver_matches_reference_at_every_depth(depth: int, jit: bool) -> None:
    """Every task-level count (the compiled path has one kernel per count up to 4 and a
    per-level loop beyond), with and without the identity level, one solver reused: 1e-10."""
    rng = np.random.default_rng(900 + depth)
    solver = RecursiveSolver(N, max_rows=6, jit=jit)
    for k in range(8):
        levels = random_stack(rng, depth, max_total_rows=N, identity_last=bool(k % 2),
                              rank_deficient=k % 3 == 0)
        np.testing.assert_allclose(solver.solve(levels), solve_recursive(levels, N).dq,
                                   atol=1e-10, rtol=0)


@pytest.mark.parametrize("depth", range(1, 9))
def test_compiled_solver_matches_reference_at_any_depth(depth: int) -> None:
    """1 to 8 task levels, full rank, rank-deficient or with a singular value in the damping
    zone, with and without the identity level: the compiled solver (one call for any depth)
    gives ``solve_recursive``'s Δq."""
    rng = np.random.default_rng(300 + depth)
    solver = RecursiveSolver(N, max_rows=4, jit=True)
    for k in range(12):
        levels = random_stack(rng, depth, max_total_rows=N, identity_last=bool(k % 2),
                              rank_deficient=k % 3 == 1, near_singular=k % 3 == 2)
        ref = solve_recursive(levels, N).dq
        np.testing.assert_allclose(solver.solve(levels), ref, rtol=0,
                                   atol=(1e-10 if k % 3 != 2 else 1e-8) * max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize("depth", range(0, 9))
def test_compiled_range_lock_matches_reference(depth: int) -> None:
    """The range lock (joints the step drives out of range held by a level above all tasks,
    then solved again) in the compiled solver against the reference ``solve_in_range``: the
    same joints held, Δq to 1e-10, and the held joints exactly on their clipped targets."""
    rng = np.random.default_rng(400 + depth)
    solver = RecursiveSolver(N, jit=True)
    held_counts = set()
    for k in range(12):
        levels = random_stack(rng, depth, max_total_rows=max(2 * depth, 14),
                              identity_last=depth == 0 or bool(k % 2))
        levels = [StackLevel(J, 0.02 * e) for J, e in levels]
        lower = -rng.uniform(0.01, 0.3, N)
        upper = rng.uniform(0.01, 0.3, N)
        q = rng.uniform(lower, upper)
        dq_ref, held_ref = solve_in_range(levels, N, q, lower, upper)
        dq, held = solver.solve_in_range(levels, q, lower, upper)
        assert held == held_ref
        np.testing.assert_allclose(dq, dq_ref, atol=1e-10, rtol=0)
        held_counts.add(held)
    assert max(held_counts) >= 1


def test_compiled_solver_takes_views_lists_and_other_layouts() -> None:
    """Non-contiguous Jacobians, lists and int errors give the NumPy path's answer."""
    rng = np.random.default_rng(14)
    big = rng.normal(size=(12, 2 * N))
    J1, J2 = big[:6, ::2], big[6:9, 1::2]  # strided views
    e1, e2, e3 = rng.normal(size=6), rng.normal(size=3), rng.normal(size=N)
    ref = solve_recursive([StackLevel(J1, e1), StackLevel(J2, e2), StackLevel(None, e3)], N).dq
    solver = RecursiveSolver(N, jit=True)
    np.testing.assert_allclose(solver.solve([(J1, e1), (J2, e2), (None, e3)]), ref, atol=1e-10)
    np.testing.assert_allclose(
        solver.solve([[J1.tolist(), e1.tolist()], (J2.copy(), e2), (None, e3)]), ref, atol=1e-10
    )
    dq = solver.solve([(np.eye(N)[:2], np.array([1, 2])), (None, np.zeros(N))])
    np.testing.assert_allclose(dq[:3], [1.0, 2.0, 0.0], atol=1e-15)


def test_fast_solver_accepts_plain_tuples_and_lists() -> None:
    J = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    dq = RecursiveSolver(3).solve([(J, [0.1, -0.2]), (None, [1.0, 1.0, 1.0])])
    np.testing.assert_allclose(dq, [0.1, -0.2, 1.0], atol=1e-15)


# --------------------------------------------------------------------------- bad input


def _both(levels: list, n: int = N) -> list:
    """Run both solvers; return the exceptions they raised."""
    errors = []
    for run in (lambda: solve_recursive(levels, n), lambda: RecursiveSolver(n).solve(levels)):
        with pytest.raises(WbcError) as info:
            run()
        errors.append(info.value)
    return errors


def test_empty_stack_raises() -> None:
    for err in _both([]):
        assert isinstance(err, SolverError)
        assert "empty" in str(err)


def test_wrong_columns_raises_naming_level_and_shape() -> None:
    rng = np.random.default_rng(13)
    levels = [StackLevel(rng.normal(size=(6, N)), np.zeros(6)),
              StackLevel(rng.normal(size=(3, 27)), np.zeros(3))]
    for err in _both(levels):
        assert isinstance(err, SolverError)
        assert "level 1" in str(err) and "(3, 27)" in str(err) and "28" in str(err)


def test_wrong_error_length_raises() -> None:
    rng = np.random.default_rng(14)
    levels = [StackLevel(rng.normal(size=(6, N)), np.zeros(5))]
    for err in _both(levels):
        assert isinstance(err, SolverError)
        assert "level 0" in str(err) and "(5,)" in str(err) and "6 rows" in str(err)


def test_one_dimensional_jacobian_raises() -> None:
    for err in _both([StackLevel(np.zeros(N), np.zeros(1))]):
        assert isinstance(err, SolverError) and "level 0" in str(err)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_values_raise(bad: float) -> None:
    rng = np.random.default_rng(15)
    J = rng.normal(size=(3, N))
    J_bad = J.copy()
    J_bad[1, 4] = bad
    e_bad = np.zeros(3)
    e_bad[2] = bad
    good = StackLevel(rng.normal(size=(6, N)), np.zeros(6))
    for err in _both([good, StackLevel(J_bad, np.zeros(3))]):
        assert isinstance(err, InvalidReference)
        assert "level 1" in str(err) and "jacobian" in str(err)
    for err in _both([good, StackLevel(J, e_bad)]):
        assert isinstance(err, InvalidReference)
        assert "level 1" in str(err) and "error" in str(err)
    q_bad = np.zeros(N)
    q_bad[0] = bad
    for err in _both([good, StackLevel(None, q_bad)]):
        assert isinstance(err, InvalidReference) and "level 1" in str(err)


def test_identity_level_must_be_last() -> None:
    levels = [StackLevel(None, np.zeros(N)), StackLevel(np.ones((2, N)), np.zeros(2))]
    for err in _both(levels):
        assert isinstance(err, SolverError)
        assert "level 0" in str(err) and "must be last" in str(err)


def test_identity_level_wrong_length() -> None:
    for err in _both([StackLevel(None, np.zeros(N - 1))]):
        assert isinstance(err, SolverError) and "(27,)" in str(err)


def test_bad_damping_and_n_raise() -> None:
    levels = [StackLevel(np.ones((2, N)), np.zeros(2))]
    with pytest.raises(InvalidGain, match="damping"):
        solve_recursive(levels, N, damping=-1e-3)
    with pytest.raises(InvalidGain, match="damping"):
        RecursiveSolver(N, damping=-1e-3)
    with pytest.raises(InvalidGain, match="threshold"):
        RecursiveSolver(N, threshold=-1.0)
    with pytest.raises(InvalidGain, match="rank_tol"):
        solve_recursive(levels, N, rank_tol=math.inf)
    for n in (0, -3, 2.5, True):
        with pytest.raises(SolverError, match="positive integer"):
            RecursiveSolver(n)  # type: ignore[arg-type]
        with pytest.raises(SolverError, match="positive integer"):
            solve_recursive(levels, n)  # type: ignore[arg-type]


def test_malformed_level_raises() -> None:
    for err in _both([np.zeros(3)]):
        assert isinstance(err, SolverError) and "level 0" in str(err)


# --------------------------------------------------------------------------- property test

_values = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False, width=64),
    st.floats(min_value=-10.0, max_value=10.0),
    st.sampled_from([0.0, 1.0, -1.0, 1e-300, 1e300, 5e-324]),
)


@st.composite
def stacks(draw: st.DrawFn) -> tuple[int, list[StackLevel], float, float]:
    n = draw(st.integers(1, N))
    k = draw(st.integers(1, 5))
    levels = []
    for _ in range(k):
        m = draw(st.integers(0, 6))
        J = draw(hnp.arrays(np.float64, (m, n), elements=_values))
        if m >= 2 and draw(st.booleans()):
            J[-1] = J[0]  # rank-deficient
        e = draw(hnp.arrays(np.float64, (m,), elements=_values))
        levels.append(StackLevel(J, e))
    if draw(st.booleans()):
        levels.append(StackLevel(None, draw(hnp.arrays(np.float64, (n,), elements=_values))))
    damping = draw(st.sampled_from([0.0, 1e-6, DEFAULT_DAMPING, 1.0, 1e6]))
    threshold = draw(st.sampled_from([0.0, 1e-6, DEFAULT_THRESHOLD, 1.0, 1e6]))
    return n, levels, damping, threshold


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stacks())
def test_property_finite_or_clean_exception(case: tuple[int, list[StackLevel], float, float]):
    """Any finite stack gives a finite Δq or a WbcError: never NaN, never a stray warning."""
    n, levels, damping, threshold = case
    runs = (
        lambda: solve_recursive(levels, n, damping, threshold).dq,
        lambda: RecursiveSolver(n, damping, threshold).solve(levels),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for run in runs:
            try:
                dq = run()
            except (SolverError, InvalidReference):
                continue
            assert dq.shape == (n,)
            assert np.all(np.isfinite(dq))


@settings(max_examples=100, deadline=None)
@given(stacks(), st.data())
def test_property_non_finite_input_is_rejected(
    case: tuple[int, list[StackLevel], float, float], data: st.DataObject
) -> None:
    n, levels, damping, threshold = case
    k = data.draw(st.integers(0, len(levels) - 1))
    J, e = levels[k]
    bad = data.draw(st.sampled_from([math.nan, math.inf, -math.inf]))
    if J is not None and J.size and data.draw(st.booleans()):
        J = J.copy()
        J.flat[data.draw(st.integers(0, J.size - 1))] = bad
    elif e.size:
        e = e.copy()
        e[data.draw(st.integers(0, e.size - 1))] = bad
    else:
        return
    levels = [*levels[:k], StackLevel(J, e), *levels[k + 1 :]]
    for run in (lambda: solve_recursive(levels, n, damping, threshold),
                lambda: RecursiveSolver(n, damping, threshold).solve(levels)):
        with pytest.raises(InvalidReference, match=f"level {k}"):
            run()

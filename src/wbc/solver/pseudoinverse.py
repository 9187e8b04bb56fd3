"""Singularity-robust pseudo-inverse for the short-fat task Jacobians of the solver.

Damping law (per singular value, after Nakamura & Hanafusa 1986 and Maciejewski & Klein
1988, who apply one λ set from σ_min to every direction):

    g(σ) = 1/σ                                   if σ ≥ ε (exact Moore-Penrose),
    g(σ) = σ / (σ² + λ(σ)²),  λ(σ)² = λ_max² (1 − (σ/ε)²)   if σ < ε,

so J⁺ = V diag(g(σ_i)) Uᵀ. Each singular value gets its own damping, so directions that are
well conditioned stay exact (the task is met exactly there and the priority of the stack is not
disturbed) and only the directions that approach a singularity are damped. g is continuous at
σ = ε (λ = 0 there) and goes to 0 as σ → 0 instead of blowing up.

Closed-form bound (r = λ_max/ε < 1/√2): sup g = 1/(2 λ_max √(1 − r²)), reached at
σ* = λ_max/√(1 − r²) < ε; for r ≥ 1/√2 the sup is 1/ε. Hence ‖J⁺e‖ ≤ max_gain·‖e‖.

Defaults, for the HOAP-3 (0.6 m tall, thigh and shank 0.105 m): task rows are position errors
(Jacobian singular values in m/rad, typically 0.05-0.3 m/rad) or orientation errors (rad/rad,
≈ 1). The direction lost with straight knees has, by a two-link leg estimate (to be checked on
the model), σ ≈ √2·0.105·sin(θ_knee/2): ≈ 0.025 m/rad at the 20° stance, → 0 at full stretch.
ε = 0.04 m/rad damps only that near-singular direction (mildly at the stance: gain 29 instead of
40 rad/m), λ_max = 0.02 m/rad caps the gain at ≈ 29 rad/m: a 5 mm error can ask for at most
≈ 0.14 rad, whatever the posture. Orientation rows (σ ≈ 1) are never damped. For comparison,
a constant λ = 0.01 (method.md's first simulation) caps the gain at 50 rad/m and damps every
direction a little.

In the task-priority solver (``wbc.solver.recursive``) this damped J⁺ makes the step of a
level only; its null-space projector is built with the exact, rank-thresholded pseudo-inverse
(``damping=0``, the same rank thresholds), so that a damped direction of a higher task is
removed from the null space completely and no lower task can take it over (Chiaverini 1997).

Cost: for J of shape (m, n) with m ≤ 6 ≪ n = 28 everything goes through the m×m Gram matrix
J Jᵀ = U diag(σ²) Uᵀ (``np.linalg.eigh``), and J⁺ = Jᵀ U diag(1/(σ² + λ²)) Uᵀ: no n×n SVD.
The σ_i are recomputed as ‖Jᵀ u_i‖, which keeps the accuracy of an SVD (relative error
≈ eps·σ_max/σ_i instead of eps·(σ_max/σ_i)² for the eigenvalues of J Jᵀ). Rank deficiency:
singular values below 1e-10·σ_max, or ≤ ``rank_tol``, are treated as exactly zero.
"""

from __future__ import annotations

import math

import numpy as np

from wbc.exceptions import InvalidGain, InvalidReference

__all__ = [
    "DEFAULT_DAMPING",
    "DEFAULT_RANK_TOL",
    "DEFAULT_THRESHOLD",
    "check_damping_params",
    "damped_gain",
    "damped_pinv",
    "max_gain",
]

DEFAULT_DAMPING = 0.02
"""λ_max, maximum damping factor (m/rad for position rows)."""

DEFAULT_THRESHOLD = 0.04
"""ε, singular value below which damping starts (m/rad for position rows)."""

DEFAULT_RANK_TOL = 1e-9
"""Singular values at or below this (same units as J) are treated as exactly zero."""

_SV_RTOL = 1e-10
"""Singular values below this fraction of σ_max are treated as zero (numerical rank)."""
_SAFE_LO = 1e-100
_SAFE_HI = 1e100


def check_damping_params(damping: float, threshold: float, rank_tol: float) -> None:
    """Raise InvalidGain unless damping, threshold and rank_tol are finite and ≥ 0."""
    for name, value in (("damping", damping), ("threshold", threshold), ("rank_tol", rank_tol)):
        try:
            v = float(value)
        except (TypeError, ValueError) as exc:
            raise InvalidGain(f"{name} must be a real number, got {value!r}") from exc
        if not math.isfinite(v) or v < 0.0:
            raise InvalidGain(f"{name} must be finite and >= 0, got {value!r}")


def damped_gain(
    sigma: np.ndarray | float,
    damping: float = DEFAULT_DAMPING,
    threshold: float = DEFAULT_THRESHOLD,
) -> np.ndarray:
    """g(σ): the gain the pseudo-inverse applies along a singular direction of value σ ≥ 0."""
    s = np.asarray(sigma, dtype=float)
    lam2 = np.zeros_like(s)
    if damping > 0.0 and threshold > 0.0:
        lam2 = damping**2 * np.clip(1.0 - (s / threshold) ** 2, 0.0, None)
    den = s * s + lam2
    return np.divide(s, den, out=np.zeros_like(s), where=den > 0.0)


def max_gain(damping: float = DEFAULT_DAMPING, threshold: float = DEFAULT_THRESHOLD) -> float:
    """sup over σ of g(σ) = the spectral-norm bound of the damped J⁺ (rad/m); inf if undamped."""
    if damping <= 0.0 or threshold <= 0.0:
        return math.inf
    r = damping / threshold
    if r * r < 0.5:
        return 1.0 / (2.0 * damping * math.sqrt(1.0 - r * r))
    return 1.0 / threshold


def _pinv_factors(J: np.ndarray, scale: float, damping: float, threshold: float,
                  rank_tol: float) -> tuple[np.ndarray, np.ndarray, list[float], list[float]]:
    """(U, W, damped weights, exact weights) of a finite, nonzero J (m ≥ 1) whose largest
    |entry| is ``scale``: (J⁺)ᵀ = U diag(w) W for either weight list.

    J is divided by c = scale only when scale is extreme, so that J Jᵀ cannot overflow;
    the weights are then 1/(c σ'² + λ²/c) with σ = c σ'. W = Uᵀ J has rows σ_i v_iᵀ, so
    (J⁺)ᵀ = U diag(w) W. σ_i² is taken as ‖W_i‖² rather than as the eigenvalue: the eigenvalues
    of J Jᵀ are only accurate to eps·σ_max², the row norms (Rayleigh quotients, second-order in
    the eigenvector error) to eps·σ_max·σ_i, as good as an SVD of J. The m ≤ 6 weights are
    computed on Python floats: cheaper than a dozen NumPy calls on 6-element arrays.

    The exact weights are 1/σ_i² for every σ_i above the rank thresholds (the same ones as the
    damped weights: both are 0 for a direction treated as rank-deficient); the exact list is the
    damped list itself (the same object) when no direction is damped.
    """
    m = J.shape[0]
    c = 1.0 if _SAFE_LO < scale < _SAFE_HI else scale
    Js = J if c == 1.0 else J / c
    U = np.linalg.eigh(Js @ Js.T)[1]
    W = U.T @ Js
    values = np.einsum("ij,ij->i", W, W).tolist()
    floor = _SV_RTOL * _SV_RTOL * max(values)
    damped = damping > 0.0 and threshold > 0.0
    lam2_c = damping * damping / c
    w = [0.0] * m
    w_exact = w
    for i, x in enumerate(values):
        if x <= floor:
            continue
        sig = math.sqrt(x) * c
        if sig <= rank_tol:
            continue
        den = x * c
        exact = 1.0 / den if den > 0.0 else 0.0
        if damped and sig < threshold:
            if w_exact is w:
                w_exact = list(w)
            r = sig / threshold
            den += lam2_c * (1.0 - r * r)
        if w_exact is not w:
            w_exact[i] = exact
        if den > 0.0:
            w[i] = 1.0 / den
    return U, W, w, w_exact


def _pinv_t(J: np.ndarray, scale: float, damping: float, threshold: float,
            rank_tol: float) -> np.ndarray:
    """(J⁺)ᵀ, shape (m, n), the damped pseudo-inverse of a finite J whose largest |entry| is
    ``scale`` (see ``_pinv_factors``)."""
    if J.shape[0] == 0 or scale == 0.0:
        return np.zeros_like(J)
    U, W, w, _ = _pinv_factors(J, scale, damping, threshold, rank_tol)
    return (U * w) @ W


def _pinv_pair_t(J: np.ndarray, scale: float, damping: float, threshold: float,
                 rank_tol: float) -> tuple[np.ndarray, np.ndarray]:
    """((J⁺)ᵀ damped, (J⁺)ᵀ exact), both (m, n), from one eigen-decomposition.

    The exact one is the rank-thresholded Moore-Penrose pseudo-inverse (``damped_pinv`` with
    ``damping=0``, same ``rank_tol``): J⁺J is then the orthogonal projector onto the row space
    of J, whatever its singular values. It is the same array as the damped one when no
    direction of J is damped. The recursive solver steps with the first and builds its null-space
    projector with the second.
    """
    if J.shape[0] == 0 or scale == 0.0:
        z = np.zeros_like(J)
        return z, z
    U, W, w, w_exact = _pinv_factors(J, scale, damping, threshold, rank_tol)
    damped_t = (U * w) @ W
    if w_exact is w:
        return damped_t, damped_t
    return damped_t, (U * w_exact) @ W


def damped_pinv(
    J: np.ndarray,
    damping: float = DEFAULT_DAMPING,
    threshold: float = DEFAULT_THRESHOLD,
    rank_tol: float = DEFAULT_RANK_TOL,
) -> np.ndarray:
    """Singularity-robust pseudo-inverse of J (m×n), shape (n, m); see the module docstring.

    ``damping`` = λ_max and ``threshold`` = ε are in J's units (m/rad for position rows);
    ``damping=0`` or ``threshold=0`` gives the exact Moore-Penrose pseudo-inverse, with singular
    values ≤ ``rank_tol`` treated as zero.
    """
    check_damping_params(damping, threshold, rank_tol)
    A = np.asarray(J, dtype=float)
    if A.ndim != 2:
        raise InvalidReference(f"jacobian must be 2-D, got shape {A.shape}")
    if A.size == 0:
        return np.zeros((A.shape[1], A.shape[0]))
    scale = float(np.abs(A).max())
    if not math.isfinite(scale):
        raise InvalidReference(f"jacobian of shape {A.shape} contains NaN or inf")
    with np.errstate(over="ignore", under="ignore"):
        return _pinv_t(A, scale, float(damping), float(threshold), float(rank_tol)).T

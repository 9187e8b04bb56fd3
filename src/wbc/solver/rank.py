"""The compiled solver's pseudo-inverse of a rank-deficient level without an
eigen-decomposition (``wbc.solver.compiled._pinv_t`` tries it between its Cholesky path and its
Jacobi eigen-decomposition). A posture level whose joints higher tasks took in part (the hands
stack's arms below both hand tasks) has exact zero singular values, which rule out the
Cholesky path; the eigen-decomposition of its 12 × 12 Gram matrix was half the hands stack's
solve. Compiled with the solver's level kernels' flags (sums re-associated, no NaN/inf
assumptions); the reference is ``wbc.solver.pseudoinverse.damped_pinv``.
"""

from __future__ import annotations

import math

from wbc import kernels

_njit_sums = kernels.compile_with(error_model="numpy", fastmath={"reassoc", "contract"})

__all__ = ["pinv_t_deficient"]


@_njit_sums
def pinv_t_deficient(Jt, damping, threshold, tol, cond2, Jpt, Jpd, G, U, W):
    """(J̃⁺)ᵀ into Jpt for a rank-deficient J̃ (m, n) whose singular values are either
    certainly zero or certainly outside the damping zone and the rank tolerance, without the
    eigen-decomposition (a posture level whose joints higher tasks took in part: the hands
    stack's arms). Rows of J̃ orthogonalised with pivoting (modified Gram-Schmidt, twice):
    J̃ = R Q + E, Q (k, n) orthonormal, every residual row ‖E_i‖ ≤ min(tol / (2 √m),
    1e-12 ‖J̃‖_F / √m), so the dropped singular values are ≤ tol / 2 (zero for the eigen path
    too) and dropping E moves the result by rounding only; then the kept ones
    are proven > c (c² = max(cond2 · trace G, (threshold + tol)², 4 tol²)) by a Cholesky
    factorisation of RᵀR − c² I, and (J̃⁺)ᵀ = R (RᵀR)⁻¹ Q. Returns False when it does not
    apply (G, U, W, Jpt, Jpd then hold scratch). Scratch: U (R), W (Q), Jpd (norms, then
    (RᵀR)⁻¹ Q), G (RᵀR and its factor)."""
    m, n = Jt.shape
    trace = 0.0
    for i in range(m):
        trace += G[i, i]
    zcut2 = min(tol * tol / (4.0 * m), 1e-24 * trace)  # ‖E‖ ≤ tol / 2 and ≤ 1e-12 ‖J̃‖_F
    cut2 = max(cond2 * trace, 4.0 * tol * tol)
    if damping > 0.0 and threshold > 0.0:
        cut2 = max(cut2, (threshold + tol) * (threshold + tol))
    res = Jpt  # the residual rows, orthogonalised in place
    for i in range(m):
        x = 0.0
        for c in range(n):
            v = Jt[i, c]
            res[i, c] = v
            x += v * v
        Jpd[i, 0] = x  # the residual's norm²
        Jpd[i, 1] = 0.0  # 1: the row was taken as a pivot
        for j in range(m):
            U[i, j] = 0.0
    k = 0
    for _ in range(m):
        best = -1.0
        p = -1
        for i in range(m):
            if Jpd[i, 1] == 0.0 and Jpd[i, 0] > best:
                best = Jpd[i, 0]
                p = i
        if p < 0 or not best > zcut2:
            break
        nrm = math.sqrt(best)
        for c in range(n):
            W[k, c] = res[p, c] / nrm
        for i in range(m):  # remove q_k from every residual row, twice (MGS2)
            if i == p:
                continue
            for _twice in range(2):
                s = 0.0
                for c in range(n):
                    s += res[i, c] * W[k, c]
                U[i, k] += s
                for c in range(n):
                    res[i, c] -= s * W[k, c]
            x = 0.0
            for c in range(n):
                x += res[i, c] * res[i, c]
            Jpd[i, 0] = x
        U[p, k] = nrm
        for c in range(n):
            res[p, c] = 0.0
        Jpd[p, 0] = 0.0
        Jpd[p, 1] = 1.0
        k += 1
    if k == 0 or k == m:  # nothing kept, or full rank (then ill-conditioned): not this path
        return False
    for i in range(m):
        if Jpd[i, 1] == 0.0 and not Jpd[i, 0] <= zcut2:
            return False
    # Q's rows orthonormal (MGS2: to rounding) and RᵀR − c² I positive definite: σ_k > c
    for shift in (cut2, 0.0):
        for a in range(k):
            for b in range(a + 1):
                s = 0.0
                for i in range(m):
                    s += U[i, a] * U[i, b]
                G[a, b] = s
        for j in range(k):  # Cholesky of (RᵀR − shift I), lower triangle of G, in place
            d = G[j, j] - shift
            for t in range(j):
                d -= G[j, t] * G[j, t]
            if not d > 0.0:
                return False
            d = math.sqrt(d)
            G[j, j] = d
            for i in range(j + 1, k):
                s = G[i, j]
                for t in range(j):
                    s -= G[i, t] * G[j, t]
                G[i, j] = s / d
    X = Jpd  # (RᵀR)⁻¹ Q, row by row: L y = Q, then Lᵀ x = y
    for i in range(k):
        inv = 1.0 / G[i, i]
        for c in range(n):
            X[i, c] = W[i, c]
        for j in range(i):
            g = G[i, j]
            for c in range(n):
                X[i, c] -= g * X[j, c]
        for c in range(n):
            X[i, c] *= inv
    for i in range(k - 1, -1, -1):
        inv = 1.0 / G[i, i]
        for j in range(i + 1, k):
            g = G[j, i]
            for c in range(n):
                X[i, c] -= g * X[j, c]
        for c in range(n):
            X[i, c] *= inv
    for i in range(m):  # (J̃⁺)ᵀ = R X
        for c in range(n):
            Jpt[i, c] = 0.0
        for j in range(k):
            r = U[i, j]
            for c in range(n):
                Jpt[i, c] += r * X[j, c]
    return True

"""The support polygon of the fall detector (`wbc.controller.safety.FallDetector`): the convex
hull of the soles' corners, how far a point lies outside it, its edges for the compiled check."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["support_polygon"]


def support_polygon(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise, (m, 2)) of 2-D points (monotone chain)."""
    pts = sorted({(x, y) for x, y in np.asarray(points, dtype=float)[:, :2].tolist()})
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _outside(hull: np.ndarray, x: float, y: float) -> float:
    """How far (x, y) lies outside a CCW convex polygon [m] (≤ 0 inside; the largest
    half-plane distance, a lower bound of the Euclidean distance outside)."""
    worst = -math.inf
    m = len(hull)
    for i in range(m):
        ax, ay = hull[i]
        bx, by = hull[(i + 1) % m]
        ex, ey = bx - ax, by - ay
        norm = math.hypot(ex, ey)
        if norm == 0:
            continue
        d = ((x - ax) * ey - (y - ay) * ex) / norm  # > 0 to the right of a CCW edge: outside
        worst = max(worst, d)
    return worst


def _edges(hull: np.ndarray) -> np.ndarray:
    """Rows ``(ax, ay, ex, ey, |e|)``: each edge of a polygon from its vertex ``a`` to the
    next, as `_outside` walks them (for ``wbc.sensing.compiled.polygon_outside``)."""
    m = len(hull)
    out = np.zeros((m, 5))
    points = hull.tolist()  # Python floats: the same arithmetic, sooner than NumPy's scalars
    for i in range(m):
        ax, ay = points[i]
        bx, by = points[(i + 1) % m]
        ex, ey = bx - ax, by - ay
        out[i] = (ax, ay, ex, ey, math.hypot(ex, ey))
    return out

"""Figures of the studies: what predicts a Monte-Carlo failure, and a gain study's objective."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

__all__ = ["save_gain_figure", "save_predictors"]


def save_predictors(rows: Sequence[dict[str, Any]], drawn: dict[str, tuple[str, str]],
                    path: Path, bins: int = 5) -> Path:
    """One panel per drawn parameter: each trial as a dot at its value, passed (1) or failed
    (0, jittered), and the pass rate per quantile bin (line)."""
    n = len(drawn)
    cols = 3
    nrows = (n + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.0 * nrows), squeeze=False)
    ok = np.array([bool(r["survived"]) for r in rows])
    jitter = np.random.default_rng(0).uniform(-0.06, 0.06, len(rows))
    for ax, (col, (label, unit)) in zip(axes.flat, drawn.items(), strict=False):
        x = np.array([np.nan if r[col] is None else float(r[col]) for r in rows])
        ax.scatter(x[ok], ok[ok] + jitter[ok], s=9, c="tab:blue", alpha=0.6, label="survived")
        ax.scatter(x[~ok], ok[~ok] + jitter[~ok], s=12, c="tab:red", alpha=0.8, label="failed")
        finite = np.isfinite(x)
        if finite.sum() >= 2 * bins:
            edges = np.unique(np.quantile(x[finite], np.linspace(0, 1, bins + 1)))
            idx = np.clip(np.searchsorted(edges, x[finite], side="right") - 1, 0, len(edges) - 2)
            centres = [np.mean(x[finite][idx == b]) for b in range(len(edges) - 1) if np.any(idx == b)]
            rates = [np.mean(ok[finite][idx == b]) for b in range(len(edges) - 1) if np.any(idx == b)]
            ax.plot(centres, rates, "k.-", label="pass rate per bin")
        ax.set_xlabel(f"{label} [{unit}]")
        ax.set_ylim(-0.15, 1.15)
        ax.set_yticks([0, 0.5, 1])
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].set_ylabel("passed (1) / failed (0)")
    axes.flat[0].legend(fontsize=7, loc="lower left")
    fig.suptitle(f"Monte-Carlo: {int(ok.sum())}/{len(rows)} survived; what predicts failure")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def save_gain_figure(points: Sequence[dict[str, Any]], names: Sequence[str], objective: str,
                     unit: str, path: Path) -> Path:
    """The objective against one gain (a line per other setting), or over two (a map)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    values = np.array([np.nan if p["objective"] is None else p["objective"] for p in points], dtype=float)
    if len(names) == 2:
        xs = sorted({p[names[0]] for p in points})
        ys = sorted({p[names[1]] for p in points})
        grid = np.full((len(ys), len(xs)), np.nan)
        for p, v in zip(points, values, strict=True):
            grid[ys.index(p[names[1]]), xs.index(p[names[0]])] = v
        mesh = ax.pcolormesh(np.arange(len(xs) + 1), np.arange(len(ys) + 1), grid, cmap="viridis")
        ax.set_xticks(np.arange(len(xs)) + 0.5, [f"{x:.3g}" for x in xs])
        ax.set_yticks(np.arange(len(ys)) + 0.5, [f"{y:.3g}" for y in ys])
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        fig.colorbar(mesh, ax=ax, label=f"{objective} [{unit}] (blank: failed)")
    else:
        name = names[0]
        others = sorted({tuple(p[k] for k in names[1:]) for p in points})
        for other in others:
            sel = [i for i, p in enumerate(points) if tuple(p[k] for k in names[1:]) == other]
            label = ", ".join(f"{k}={v:.3g}" for k, v in zip(names[1:], other, strict=True)) or None
            ax.plot([points[i][name] for i in sel], values[sel], "o-", label=label)
        ax.set_xlabel(name)
        ax.set_ylabel(f"{objective} [{unit}]")
        ax.grid(alpha=0.3)
        if len(others) > 1:
            ax.legend(fontsize=7)
    ax.set_title(f"gain study: {objective}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

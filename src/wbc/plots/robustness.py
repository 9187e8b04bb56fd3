"""Figures of the robustness experiments: the push-recovery map and the soak test."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

#: colour and label of each ZMP regulator mode
MODE_STYLE = {
    "damping": ("tab:blue", "with ZMP regulation (damping)"),
    "paper": ("tab:green", "with the paper's PD"),
    "off": ("tab:red", "without ZMP regulation"),
}


Largest = Mapping[str, Mapping[str, Mapping[float, float]]]
"""kind (``"short"``, ``"sustained"``) → ZMP mode → direction [deg] → the largest push survived
(impulse [N·s] or force [N]): `wbc.scenarios.sweep.SweepResult.largest`."""


def push_map_figure(
    largest: Largest, short_duration: float = 0.1, sustained_duration: float = 1.5
) -> plt.Figure:
    """Polar plots of the largest push survived per direction, one curve per ZMP mode: short
    pushes by impulse [N·s] (left), sustained ones by force [N] (right). 0° is forward, 90° to
    the robot's left (counter-clockwise, seen from above)."""
    kinds = [k for k in ("short", "sustained") if any(largest.get(k, {}).values())]
    modes = sorted({m for k in kinds for m, best in largest[k].items() if best},
                   key=lambda m: list(MODE_STYLE).index(m) if m in MODE_STYLE else 99)
    fig, axes = plt.subplots(1, len(kinds), figsize=(6.2 * len(kinds), 6.0),
                             subplot_kw={"projection": "polar"}, squeeze=False)
    for ax, kind in zip(axes[0], kinds, strict=True):
        for mode in modes:
            best = largest[kind].get(mode)
            if not best:
                continue
            d = np.radians(np.array(list(best)))
            v = np.array(list(best.values()))
            order = np.argsort(d)
            d, v = np.append(d[order], d[order][0]), np.append(v[order], v[order][0])
            colour, label = MODE_STYLE.get(mode, ("k", mode))
            ax.plot(d, v, "o-", color=colour, label=label)
            ax.fill(d, v, color=colour, alpha=0.12)
        ax.set_theta_zero_location("N")  # forward up
        ax.set_theta_direction(1)  # counter-clockwise: 90° = left
        ax.set_xticks(np.radians([0, 45, 90, 135, 180, 225, 270, 315]))
        ax.set_xticklabels(["0°\nforward", "45°", "90°\nleft", "135°", "180°\nbackward", "225°",
                            "270°\nright", "315°"])
        if kind == "short":
            ax.set_title(f"largest short push survived ({short_duration:g} s) [N·s]", pad=24)
        else:
            ax.set_title(f"largest sustained push survived ({sustained_duration:g} s) [N]", pad=24)
        ax.legend(loc="lower center", bbox_to_anchor=(0.5, -0.22), fontsize=9)
    fig.suptitle("HOAP-3 push-recovery map (standing, push at the torso CoM)")
    fig.tight_layout()
    return fig


def save_push_map(largest: Largest, path: Path, short_duration: float = 0.1,
                  sustained_duration: float = 1.5) -> Path:
    """`push_map_figure` written to ``path`` (PNG)."""
    fig = push_map_figure(largest, short_duration, sustained_duration)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def soak_figure(log: dict[str, np.ndarray], summary: dict[str, Any]) -> plt.Figure:
    """The soak test: joint drift |q(t) − q(0)| (max over joints, and the three joints that
    drift most), tick time median and p99 per window, ZMP error RMS per window."""
    t = log["time"]
    joints = [c[2:] for c in log if c.startswith("q_")]
    q = np.column_stack([log[f"q_{j}"] for j in joints])
    drift = np.abs(q - q[0])
    fig, axes = plt.subplots(3, 1, figsize=(9, 8.5), sharex=True)
    ax = axes[0]
    ax.plot(t, drift.max(axis=1), "k", lw=1.2, label="max over joints")
    for j in np.argsort(drift.max(axis=0))[::-1][:3]:
        ax.plot(t, drift[:, j], lw=0.8, label=joints[j])
    ax.axhline(summary["drift_bound_rad"], color="r", ls="--", lw=0.8, label="bound")
    ax.set_ylabel("|q(t) − q(0)| [rad]")
    ax.legend(loc="upper left", fontsize=8, ncol=3)
    w = summary["windows"]
    mid = np.array([x["start_s"] for x in w]) + 0.5 * summary["window_s"]
    ax = axes[1]
    ax.plot(mid, [x["tick_us_median"] for x in w], "o-", label="median")
    ax.plot(mid, [x["tick_us_p99"] for x in w], "s-", label="p99")
    ax.axhline(1000.0, color="r", ls="--", lw=0.8, label="budget (1 ms)")
    ax.set_ylabel("tick time [µs]")
    ax.set_yscale("log")
    ax.legend(loc="upper left", fontsize=8)
    ax = axes[2]
    ax.plot(mid, [x["zmp_err_rms_mm"] for x in w], "o-")
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel("ZMP error RMS [mm]")
    ax.set_xlabel("time [s]")
    verdict = "passed" if summary["passed"] else "FAILED"
    fig.suptitle(f"soak: {summary['duration_s']:.0f} s standing, force noise "
                 f"{summary['force_noise_n']:g} N, encoder noise {summary['encoder_noise_rad']:g} "
                 f"rad ({verdict})")
    fig.tight_layout()
    return fig


def save_soak_figure(log: dict[str, np.ndarray], summary: dict[str, Any], path: Path) -> Path:
    fig = soak_figure(log, summary)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

"""Figures of a run, as in the paper: pure functions of a log (``{column: array}``)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

Log = dict[str, np.ndarray]

#: joints shown in the joint-trajectory figure (the paper's Fig. 9 shows legs and trunk)
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")


def zmp_figure(log: Log, title: str = "") -> plt.Figure:
    """ZMP x and y of each foot (its own sole frame) and the forces W_left, W_right.

    The paper's Fig. 7 and 10; shaded: the push.
    """
    t = log["time"]
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for ax, axis, name in ((axes[0], "x", "frontal"), (axes[1], "y", "lateral")):
        ax.plot(t, 1000 * log[f"zmp_left_{axis}"], label="left foot")
        ax.plot(t, 1000 * log[f"zmp_right_{axis}"], label="right foot")
        ax.axhline(0.0, color="k", lw=0.6)
        limit = 41.5 if axis == "x" else 23.5
        for s in (-1, 1):
            ax.axhline(s * limit, color="grey", ls=":", lw=0.8)
        ax.set_ylabel(f"ZMP {axis} ({name}) [mm]")
        ax.legend(loc="upper right")
    axes[2].plot(t, log["w_left"], label="W_left")
    axes[2].plot(t, log["w_right"], label="W_right")
    axes[2].set_ylabel("force amplitude [N]")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(loc="upper right")
    _shade_push(axes, log)
    fig.suptitle(title or "ZMP per foot and force amplitudes")
    fig.tight_layout()
    return fig


def joints_figure(log: Log, title: str = "") -> plt.Figure:
    """Joint trajectories of the legs and the waist (the paper's Fig. 9)."""
    t = log["time"]
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for ax, side in ((axes[0], "l"), (axes[1], "r")):
        for j in LEG_JOINTS:
            ax.plot(t, np.degrees(log[f"q_{side}_{j}"]), label=j)
        ax.set_ylabel(f"{'left' if side == 'l' else 'right'} leg [deg]")
        ax.legend(loc="upper right", ncol=3, fontsize=8)
    axes[2].plot(t, np.degrees(log["q_waist_pitch"]), label="waist_pitch")
    for arm in ("l_shoulder_pitch", "r_shoulder_pitch", "l_elbow", "r_elbow"):
        axes[2].plot(t, np.degrees(log[f"q_{arm}"]), label=arm, lw=0.8)
    axes[2].set_ylabel("trunk and arms [deg]")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(loc="upper right", ncol=3, fontsize=8)
    fig.suptitle(title or "joint trajectories")
    fig.tight_layout()
    return fig


def com_figure(log: Log, title: str = "") -> plt.Figure:
    """CoM and its reference in the reference sole frame, and the regulator's injection."""
    t = log["time"]
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for ax, axis in zip(axes, "xyz", strict=True):
        ax.plot(t, 1000 * log[f"com_{axis}"], label="CoM")
        ax.plot(t, 1000 * log[f"com_ref_{axis}"], "--", label="reference")
        if axis != "z":
            ax.plot(t, 1000 * (log[f"com_ref_{axis}"] + log[f"inj_{axis}"]), ":",
                    label="reference + ZMP injection")
        ax.set_ylabel(f"CoM {axis} [mm]")
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    _shade_push(axes, log)
    fig.suptitle(title or "centre of mass")
    fig.tight_layout()
    return fig


def _shade_push(axes: np.ndarray, log: Log) -> None:
    pushing = np.hypot(log["push_x"], log["push_y"]) > 0
    if not np.any(pushing):
        return
    t = log["time"][pushing]
    for ax in axes:
        ax.axvspan(t[0], t[-1], color="orange", alpha=0.25, lw=0)


def save_figures(log: Log, out: Path, title: str = "") -> list[Path]:
    """Write ``zmp.png``, ``joints.png`` and ``com.png`` into ``out``."""
    paths = []
    for name, make in (("zmp", zmp_figure), ("joints", joints_figure), ("com", com_figure)):
        fig = make(log, title)
        path = out / f"{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths

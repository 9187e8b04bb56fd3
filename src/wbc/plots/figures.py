"""Figures of a run, as in the paper: pure functions of a log (``{column: array}``).

Every figure shades the push (``push_x``, ``push_y`` non-zero) and, given ``fall_time`` [s]
(``summary.json``'s ``fall_time_s``), marks the fall with a vertical line; both are in the
legends.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

Log = dict[str, np.ndarray]

#: joints shown in the joint-trajectory figure (the paper's Fig. 9 shows legs and trunk)
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")

#: HOAP-3's force-sensor lines about the sole centre [mm]: ±41.5 (x), ±23.5 (y)
SENSOR_LINES_MM = {"x": 41.5, "y": 23.5}

_LEGEND = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0, "fontsize": 8}


def zmp_figure(log: Log, title: str = "", fall_time: float | None = None) -> plt.Figure:
    """ZMP x and y of each foot (its own sole frame) and the forces W_left, W_right.

    The paper's Fig. 7 and 10; dotted: the sensor lines (the ZMP cannot leave them), shaded:
    the push.
    """
    t = log["time"]
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for ax, axis, name in ((axes[0], "x", "frontal"), (axes[1], "y", "lateral")):
        ax.plot(t, 1000 * log[f"zmp_left_{axis}"], label="left foot")
        ax.plot(t, 1000 * log[f"zmp_right_{axis}"], "--", label="right foot")
        ax.axhline(0.0, color="k", lw=0.6)
        limit = SENSOR_LINES_MM[axis]
        for s in (-1, 1):
            ax.axhline(s * limit, color="grey", ls=":", lw=0.8,
                       label=f"sensor lines (±{limit:g} mm)" if s > 0 else None)
        ax.set_ylabel(f"ZMP {axis} ({name}) [mm]\nin its sole frame")
    axes[2].plot(t, log["w_left"], label="W_left")
    axes[2].plot(t, log["w_right"], "--", label="W_right")
    axes[2].set_ylabel("force amplitude [N]")
    axes[2].set_xlabel("time [s]")
    _mark_events(axes, log, fall_time)
    fig.suptitle(title or "ZMP per foot and force amplitudes")
    fig.tight_layout()
    return fig


def joints_figure(log: Log, title: str = "", fall_time: float | None = None) -> plt.Figure:
    """Joint trajectories of the legs and the waist (the paper's Fig. 9); arms: left solid,
    right dashed."""
    t = log["time"]
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for ax, side in ((axes[0], "l"), (axes[1], "r")):
        for j in LEG_JOINTS:
            ax.plot(t, np.degrees(log[f"q_{side}_{j}"]), label=j)
        ax.set_ylabel(f"{'left' if side == 'l' else 'right'} leg [deg]")
    axes[2].plot(t, np.degrees(log["q_waist_pitch"]), label="waist_pitch", color="k")
    for joint, color in (("shoulder_pitch", "C0"), ("elbow", "C1")):
        for side, style in (("l", "-"), ("r", "--")):
            axes[2].plot(t, np.degrees(log[f"q_{side}_{joint}"]), style, color=color, lw=0.9,
                         label=f"{side}_{joint}")
    axes[2].set_ylabel("trunk and arms [deg]")
    axes[2].set_xlabel("time [s]")
    _mark_events(axes, log, fall_time)
    fig.suptitle(title or "joint trajectories")
    fig.tight_layout()
    return fig


def com_figure(log: Log, title: str = "", fall_time: float | None = None) -> plt.Figure:
    """CoM and its reference in the reference-sole frame, and the regulator's injection."""
    t = log["time"]
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for ax, axis in zip(axes, "xyz", strict=True):
        ax.plot(t, 1000 * log[f"com_{axis}"], label="CoM")
        ax.plot(t, 1000 * log[f"com_ref_{axis}"], "--", label="reference")
        if axis != "z":
            ax.plot(t, 1000 * (log[f"com_ref_{axis}"] + log[f"inj_{axis}"]), ":",
                    label="reference + ZMP injection")
        ax.set_ylabel(f"CoM {axis} [mm]")
    axes[0].set_title("in the reference-sole frame (origin at the reference sole's centre; "
                      "x forward, y left, z up)", fontsize=9)
    axes[-1].set_xlabel("time [s]")
    _mark_events(axes, log, fall_time)
    fig.suptitle(title or "centre of mass")
    fig.tight_layout()
    return fig


def _mark_events(axes: np.ndarray, log: Log, fall_time: float | None) -> None:
    """Shade the push, draw the fall, and put each axis's legend outside it, on the right."""
    pushing = np.hypot(log["push_x"], log["push_y"]) > 0
    t = log["time"][pushing]
    for ax in axes:
        if t.size:
            ax.axvspan(t[0], t[-1], color="orange", alpha=0.25, lw=0, label="push")
        if fall_time is not None:
            ax.axvline(fall_time, color="red", lw=1.2, label=f"fell at {fall_time:.2f} s")
        ax.legend(**_LEGEND)


def save_figures(log: Log, out: Path, title: str = "", fall_time: float | None = None) -> list[Path]:
    """Write ``zmp.png``, ``joints.png`` and ``com.png`` into ``out``; ``fall_time`` [s]: mark
    the fall."""
    paths = []
    for name, make in (("zmp", zmp_figure), ("joints", joints_figure), ("com", com_figure)):
        fig = make(log, title, fall_time)
        path = out / f"{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths

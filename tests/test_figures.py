"""The run figures: what their legends and labels say."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from wbc.plots.figures import LEG_JOINTS, com_figure, joints_figure, zmp_figure


@pytest.fixture
def log() -> dict[str, np.ndarray]:
    t = np.arange(0.0, 2.0, 0.005)
    log = {"time": t, "push_x": np.where((t >= 0.5) & (t < 0.6), 10.0, 0.0), "push_y": 0 * t}
    for name in ("zmp_left_x", "zmp_left_y", "zmp_right_x", "zmp_right_y", "inj_x", "inj_y",
                 "com_x", "com_y", "com_z", "com_ref_x", "com_ref_y", "com_ref_z"):
        log[name] = 0.001 * np.sin(t)
    log["w_left"] = log["w_right"] = 43.0 + 0 * t
    for side in "lr":
        for joint in (*LEG_JOINTS, "shoulder_pitch", "elbow"):
            log[f"q_{side}_{joint}"] = 0.3 + 0 * t  # left and right arms on the same line
    log["q_waist_pitch"] = 0 * t
    return log


def labels(ax) -> list[str]:
    return [text.get_text() for text in ax.get_legend().get_texts()]


@pytest.mark.parametrize("make", [zmp_figure, joints_figure, com_figure])
def test_push_and_fall_are_in_every_legend_outside_the_plot(log, make):
    fig = make(log, "t", fall_time=1.25)
    fig.canvas.draw()
    for ax in fig.axes:
        assert "push" in labels(ax) and "fell at 1.25 s" in labels(ax)
        fall = [line for line in ax.get_lines() if line.get_label() == "fell at 1.25 s"]
        assert fall and fall[0].get_xdata()[0] == 1.25
        legend = ax.get_legend().get_window_extent()
        assert legend.x0 >= ax.get_window_extent().x1  # beside the curves, not over them
    plt.close(fig)


def test_without_a_fall_or_push_nothing_is_marked(log):
    log["push_x"][:] = 0.0
    fig = zmp_figure(log)
    assert not any(label.startswith(("fell", "push")) for ax in fig.axes for label in labels(ax))
    plt.close(fig)


def test_zmp_sensor_lines_are_in_the_legend(log):
    fig = zmp_figure(log)
    assert "sensor lines (±41.5 mm)" in labels(fig.axes[0])
    assert "sensor lines (±23.5 mm)" in labels(fig.axes[1])
    plt.close(fig)


def test_left_and_right_arms_differ_in_line_style(log):
    fig = joints_figure(log)
    style = {line.get_label(): line.get_linestyle() for line in fig.axes[2].get_lines()}
    for joint in ("shoulder_pitch", "elbow"):
        assert style[f"l_{joint}"] != style[f"r_{joint}"]
    plt.close(fig)


def test_com_figure_names_its_frame(log):
    fig = com_figure(log)
    assert "reference-sole frame" in fig.axes[0].get_title()
    plt.close(fig)


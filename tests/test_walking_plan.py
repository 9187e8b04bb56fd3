"""The walking plan (wbc.walking): footsteps, bounds, ZMP reference, preview control, swing, pattern.

Truths used: displacements and spacings computed from the plan's poses by hand, sole overlap by
brute-force sampling of the rectangles, the cart-table ZMP by finite differences of the CoM, the
exact discretisation of the cart-table by a matrix exponential, the analytic LIP solution.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from wbc.exceptions import FootstepError, WalkingError, WbcError
from wbc.walking.footsteps import (
    Footstep,
    FootstepClipped,
    FootstepPlan,
    StepBounds,
    StepCommand,
    load_footsteps,
    plan_footsteps,
)
from wbc.walking.geometry import compose, relative, sole_distance, wrap
from wbc.walking.pattern import WalkPattern
from wbc.walking.preview import PreviewController, cart_table, dcm, omega
from wbc.walking.swing import swing_trajectory
from wbc.walking.zmp_plan import convex_hull, polygon_depth, support_polygon, zmp_reference

B = StepBounds()
W = B.nominal_width
ZC = 0.2


def plan_quiet(command: StepCommand, **kw) -> FootstepPlan:
    """A plan that must not need clipping (a FootstepClipped warning fails the test)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", FootstepClipped)
        return plan_footsteps(command, **kw)


def feet_after(plan: FootstepPlan, k: int) -> dict:
    """Where the feet stand after the first ``k`` steps."""
    feet = {"left": plan.left, "right": plan.right}
    for step in plan.steps[:k]:
        feet[step.side] = step.pose
    return feet


def assert_side_by_side(feet: dict, centre: tuple[float, float, float]) -> None:
    """Both feet at the nominal width about ``centre``, parallel to it."""
    for side, sign in (("left", 1.0), ("right", -1.0)):
        assert np.allclose(feet[side][:2], compose(centre, (0.0, sign * W / 2, 0.0))[:2], atol=1e-12)
        assert abs(wrap(feet[side][2] - centre[2])) < 1e-12


# ---------------------------------------------------------------- footsteps from a command


def test_forward_walk_steps_alternate_stride_and_closing_step():
    plan = plan_quiet(StepCommand(6, step_length=0.05))
    assert len(plan.steps) == 7  # six steps and the closing step
    assert [s.side for s in plan.steps] == ["left", "right"] * 3 + ["left"]
    for k, step in enumerate(plan.steps[:6], 1):
        stance = feet_after(plan, k - 1)["right" if step.side == "left" else "left"]
        dx, dy, dyaw = relative(stance, step.pose)
        assert dx == pytest.approx(0.05) and abs(dy) == pytest.approx(W) and dyaw == 0.0
        assert step.x == pytest.approx(0.05 * k)  # the walking frame moves 0.05 per step
    assert_side_by_side(feet_after(plan, 7), (0.30, 0.0, 0.0))


def test_backward_walk():
    plan = plan_quiet(StepCommand(4, step_length=-0.04))
    assert plan.steps[0].side == "left" and len(plan.steps) == 5
    assert [s.x for s in plan.steps[:4]] == pytest.approx([-0.04, -0.08, -0.12, -0.16])
    assert_side_by_side(plan.final_feet(), (-0.16, 0.0, 0.0))


@pytest.mark.parametrize("lateral", [0.02, -0.025])
@pytest.mark.parametrize("steps", [3, 4])
def test_lateral_walk_leading_foot_steps_out_and_midpoint_moves_per_step(lateral, steps):
    plan = plan_quiet(StepCommand(steps, lateral=lateral))
    lead = "left" if lateral > 0 else "right"
    assert plan.steps[0].side == lead
    for k in range(1, steps + 1):
        feet = feet_after(plan, k)
        spacing = feet["left"][1] - feet["right"][1]
        assert spacing >= W - 1e-12  # the feet never come closer than nominal
        if k < steps:  # the midpoint of the feet moves by `lateral` per step
            assert 0.5 * (feet["left"][1] + feet["right"][1]) == pytest.approx(k * lateral)
        assert feet["left"][0] == feet["right"][0] == 0.0
    assert_side_by_side(plan.final_feet(), (0.0, steps * lateral, 0.0))


@pytest.mark.parametrize("turn", [0.25, -0.2])
def test_turning_in_place(turn):
    plan = plan_quiet(StepCommand(5, turn=turn))
    assert plan.steps[0].side == ("left" if turn > 0 else "right")
    for k, step in enumerate(plan.steps[:5], 1):
        stance = feet_after(plan, k - 1)["right" if step.side == "left" else "left"]
        assert relative(stance, step.pose)[2] == pytest.approx(turn)
        assert step.yaw == pytest.approx(k * turn)
    assert_side_by_side(plan.final_feet(), (0.0, 0.0, 5 * turn))


def test_walking_on_an_arc_ends_where_the_per_step_motions_compose():
    cmd = StepCommand(8, step_length=0.04, turn=0.1)
    plan = plan_quiet(cmd)
    frame = (0.0, 0.0, 0.0)
    for _ in range(8):
        frame = compose(frame, (0.04, 0.0, 0.1))
    assert_side_by_side(plan.final_feet(), frame)


def test_stepping_in_place_and_zero_steps():
    plan = plan_quiet(StepCommand(3))
    assert len(plan.steps) == 4
    assert all(s.pose == ({"left": plan.left, "right": plan.right}[s.side]) for s in plan.steps)
    empty = plan_quiet(StepCommand(0))
    assert empty.steps == () and empty.t_end == pytest.approx(2.0)  # two step_time of standing
    assert empty.support(0.5) == "double"


def test_first_foot_can_be_chosen():
    plan = plan_quiet(StepCommand(2, step_length=0.03, first="right"))
    assert [s.side for s in plan.steps] == ["right", "left", "right"]


def test_timing_and_support_phases():
    cmd = StepCommand(3, step_length=0.05, step_time=0.6, double_support=0.25,
                      initial_double_support=0.8, final_double_support=0.7)
    plan = plan_quiet(cmd, t_start=1.0)
    t = 1.0 + 0.8
    for step in plan.steps:
        assert step.t_lift == pytest.approx(t + 0.15) and step.t_land == pytest.approx(t + 0.6)
        t += 0.6
    assert plan.t_end == pytest.approx(t + 0.7)
    s0 = plan.steps[0]  # the left foot swings: the right one stands alone
    assert plan.support(s0.t_lift - 1e-6) == "double"
    assert plan.support(s0.t_lift) == "right"
    assert plan.support(0.5 * (s0.t_lift + s0.t_land)) == "right"
    assert plan.support(s0.t_land) == "double"
    assert plan.support(plan.steps[1].t_lift + 0.01) == "left"
    assert plan.support(plan.t_end) == "double"
    mid = plan.feet_at(0.5 * (s0.t_lift + s0.t_land))
    assert mid["left"][0] == pytest.approx(0.025)  # half-way through the quintic blend
    assert mid["right"] == plan.right


# ---------------------------------------------------------------- bounds and clipping


def test_too_long_steps_are_clipped_with_a_warning_and_still_close():
    with pytest.warns(FootstepClipped, match="forward"):
        plan = plan_footsteps(StepCommand(4, step_length=0.12))
    assert [s.x for s in plan.steps[:4]] == pytest.approx([0.08, 0.16, 0.24, 0.32])
    assert_side_by_side(plan.final_feet(), (0.32, 0.0, 0.0))
    with pytest.warns(FootstepClipped, match="turn"):
        plan_footsteps(StepCommand(2, turn=0.5))
    with pytest.warns(FootstepClipped, match="width"):
        plan_footsteps(StepCommand(2, lateral=0.05))


def test_toe_in_overlap_is_resolved_by_widening():
    bounds = StepBounds(nominal_width=0.083, max_turn=0.3)
    stance = (0.0, 0.0, 0.0)
    target = (0.04, -0.083, 0.3)  # right foot, turned toward the left one
    assert sole_distance(stance, target, bounds.sole_size) < bounds.clearance
    pose, notes = bounds.clip(stance, "right", target)
    assert notes and "clearance" in notes[0]
    assert sole_distance(stance, pose, bounds.sole_size) >= bounds.clearance - 1e-6
    assert relative(stance, pose)[2] == pytest.approx(0.3)
    assert bounds.violations(stance, "right", pose) == []
    with pytest.warns(FootstepClipped, match="clearance"):
        plan_footsteps(StepCommand(3, turn=0.3), bounds=bounds)


def brute_distance(a, b, size, n=60) -> float:
    """Distance of two rectangles by sampling: 0 if a sample of one lies inside the other."""
    u = np.linspace(-0.5, 0.5, n)
    grid = np.array([(x, y) for x in u * size[0] for y in u * size[1]])

    def world(pose, pts):
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return pts @ np.array([[c, s], [-s, c]]) + np.array(pose[:2])

    def local(pose, pts):
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return (pts - np.array(pose[:2])) @ np.array([[c, -s], [s, c]])

    pa = world(a, grid)
    half = np.array(size) / 2 + 1e-12
    if np.any(np.all(np.abs(local(b, pa)) <= half, axis=1)):
        return 0.0
    edge = np.concatenate([grid[np.isclose(np.abs(grid[:, 0]), size[0] / 2)],
                           grid[np.isclose(np.abs(grid[:, 1]), size[1] / 2)]])
    ea, eb = world(a, edge), world(b, edge)
    return float(np.min(np.linalg.norm(ea[:, None] - eb[None], axis=2)))


def test_sole_distance_matches_brute_force():
    rng = np.random.default_rng(3)
    size = (0.108, 0.073)
    for _ in range(40):
        a = (0.0, 0.0, rng.uniform(-0.5, 0.5))
        b = (rng.uniform(-0.15, 0.15), rng.uniform(-0.15, 0.15), rng.uniform(-1.0, 1.0))
        exact, brute = sole_distance(a, b, size), brute_distance(a, b, size)
        if brute == 0.0:
            assert exact == 0.0
        else:  # sampling overestimates by at most about the sample spacing
            assert exact <= brute + 1e-9 and brute - exact < 2.5e-3, (a, b)
    assert sole_distance((0, 0, 0), (0, 0.083, 0), size) == pytest.approx(0.01)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    steps=st.integers(1, 8),
    length=st.floats(-0.15, 0.15),
    lateral=st.floats(-0.08, 0.08),
    turn=st.floats(-0.7, 0.7),
    first=st.sampled_from([None, "left", "right"]),
)
def test_random_commands_never_violate_the_bounds(steps, length, lateral, turn, first):
    cmd = StepCommand(steps, step_length=length, lateral=lateral, turn=turn, first=first)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FootstepClipped)
        plan = plan_footsteps(cmd)
    assert len(plan.steps) == steps + 1
    for k, step in enumerate(plan.steps):
        stance = feet_after(plan, k)["right" if step.side == "left" else "left"]
        assert B.violations(stance, step.side, step.pose) == [], (k, step)
        assert brute_distance(stance, step.pose, B.sole_size, n=24) >= B.clearance - 2e-3
    final = plan.final_feet()
    rel = relative(final["right"], final["left"])
    assert rel[0] == pytest.approx(0.0, abs=1e-9) and rel[2] == pytest.approx(0.0, abs=1e-9)


def test_bounds_from_the_robot(robot):
    bounds = StepBounds.from_robot(robot)
    assert bounds.sole_size == (0.108, 0.073)
    assert bounds.min_width == pytest.approx(0.083)
    assert bounds.nominal_width == pytest.approx(0.126, abs=1e-3)  # HOAP-3's stance keyframe
    custom = dataclasses.replace(robot, config={**robot.config, "walking": {"max_forward": 0.06}})
    assert StepBounds.from_robot(custom).max_forward == 0.06
    assert StepBounds.from_robot(custom, max_forward=0.07).max_forward == 0.07
    bad = dataclasses.replace(robot, config={**robot.config, "walking": {"max_forwrd": 0.06}})
    with pytest.raises(FootstepError, match="max_forwrd"):
        StepBounds.from_robot(bad)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"steps": -1}, "steps"), ({"steps": 2.5}, "steps"), ({"steps": 2, "step_time": 0}, "step_time"),
     ({"steps": 2, "double_support": 1.0}, "double_support"), ({"steps": 2, "first": "middle"}, "first"),
     ({"steps": 2, "step_length": float("nan")}, "step_length"),
     ({"steps": 2, "final_double_support": -1}, "final_double_support")],
)
def test_command_validation_names_the_field(kwargs, field):
    with pytest.raises(FootstepError, match=field):
        StepCommand(**kwargs)


def test_bounds_validation():
    with pytest.raises(FootstepError, match="min_width"):
        StepBounds(min_width=0.07)  # parallel soles would be closer than the clearance
    with pytest.raises(FootstepError, match="nominal_width"):
        StepBounds(nominal_width=0.2)
    assert issubclass(FootstepError, WbcError)


def test_plan_rejects_overlapping_steps():
    step = Footstep("left", 0.05, W / 2, 0.0, 1.0, 1.4)
    with pytest.raises(FootstepError, match="step 2"):
        FootstepPlan((step, dataclasses.replace(step, side="right", t_lift=1.2)), (0, W / 2, 0),
                     (0, -W / 2, 0), 0.0, 3.0)


# ---------------------------------------------------------------- footstep files

CSV = "foot,x,y,yaw,time\nleft,0.04,0.063,0.0,1.4\nright,0.08,-0.063,0.1,1.9\nleft,0.08,0.063,0.1,2.4\n"


def test_load_csv_and_yaml_give_the_same_plan(tmp_path):
    (tmp_path / "steps.csv").write_text(CSV)
    (tmp_path / "steps.yaml").write_text(
        "- {foot: left, x: 0.04, y: 0.063, yaw: 0.0, time: 1.4}\n"
        "- {foot: right, x: 0.08, y: -0.063, yaw: 0.1, time: 1.9}\n"
        "- {foot: left, x: 0.08, y: 0.063, yaw: 0.1, time: 2.4}\n")
    a = load_footsteps(tmp_path / "steps.csv", double_support=0.1, initial_double_support=1.0)
    b = load_footsteps(tmp_path / "steps.yaml", double_support=0.1, initial_double_support=1.0)
    assert a.steps == b.steps
    assert [s.side for s in a.steps] == ["left", "right", "left"]
    assert [s.t_land for s in a.steps] == [1.4, 1.9, 2.4]
    assert [s.t_lift for s in a.steps] == pytest.approx([1.0, 1.5, 2.0])
    assert a.steps[1].pose == (0.08, -0.063, 0.1)
    assert a.t_end == pytest.approx(3.4)


def test_same_foot_twice_is_allowed(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("foot,x,y,yaw,time\nleft,0.03,0.063,0,1.5\nleft,0.06,0.063,0,2.0\n")
    plan = load_footsteps(path)
    assert [s.side for s in plan.steps] == ["left", "left"]
    assert plan.support(1.8) == "right"


@pytest.mark.parametrize(
    ("text", "match"),
    [("foot,x,y,time\nleft,0,0.06,1.5\n", "yaw"),
     ("foot,x,y,yaw,time\nmiddle,0,0.06,0,1.5\n", "line 2: foot"),
     ("foot,x,y,yaw,time\nleft,0,0.06,0,1.5\nright,abc,-0.06,0,2.0\n", "line 3: x"),
     ("foot,x,y,yaw,time\nleft,0,0.06,0,1.5\nright,0,-0.06,0,1.2\n", "line 3: time"),
     ("foot,x,y,yaw,time\nleft,0,0.06,0,0.5\n", "line 2: time"),
     ("foot,x,y,yaw,time\nleft,0,0.06,,1.5\n", "missing yaw"),
     ("foot,x,y,yaw,time\n", "no footsteps")],
)
def test_bad_csv_files_name_the_row(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(FootstepError, match=match):
        load_footsteps(path)


def test_bad_yaml_and_other_files(tmp_path):
    (tmp_path / "a.yaml").write_text("foot: left\n")
    with pytest.raises(FootstepError, match="list"):
        load_footsteps(tmp_path / "a.yaml")
    (tmp_path / "b.yaml").write_text("- {foot: left, x: 0, y: 0.06, yaw: 0, time: 1.5}\n- 3\n")
    with pytest.raises(FootstepError, match="footstep 2"):
        load_footsteps(tmp_path / "b.yaml")
    (tmp_path / "c.yaml").write_text("- [unclosed\n")
    with pytest.raises(FootstepError, match="YAML"):
        load_footsteps(tmp_path / "c.yaml")
    with pytest.raises(FootstepError, match="not found"):
        load_footsteps(tmp_path / "missing.csv")
    (tmp_path / "d.txt").write_text(CSV)
    with pytest.raises(FootstepError, match=r"\.csv"):
        load_footsteps(tmp_path / "d.txt")


def test_file_steps_out_of_bounds_are_clipped(tmp_path):
    path = tmp_path / "far.csv"
    path.write_text("foot,x,y,yaw,time\nleft,0.2,0.063,0,1.5\n")
    with pytest.warns(FootstepClipped, match="far.csv line 2"):
        plan = load_footsteps(path)
    assert plan.steps[0].x == pytest.approx(0.08)


# ---------------------------------------------------------------- ZMP reference


def test_geometry_helpers():
    square = convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]]))
    assert len(square) == 4
    assert polygon_depth(np.array([[0.5, 0.5], [0.1, 0.5], [2.0, 0.5]]), square) == pytest.approx(
        [0.5, 0.1, -1.0])


@pytest.mark.parametrize(
    "command",
    [StepCommand(6, step_length=0.05), StepCommand(5, lateral=-0.02), StepCommand(6, turn=0.25),
     StepCommand(6, step_length=0.04, turn=-0.15, step_time=0.7, double_support=0.3)],
)
def test_zmp_reference_stays_inside_the_support_polygon_with_margin(command):
    plan = plan_quiet(command)
    margin = 0.03
    t, zmp = zmp_reference(plan, 0.001, margin)
    assert t[0] == plan.t_start and t[-1] == pytest.approx(plan.t_end)
    for i in range(0, len(t), 7):
        support = plan.support(t[i])
        polygon = support_polygon(plan.feet_at(t[i]), support, plan.sole_size)
        assert polygon_depth(zmp[i:i + 1], polygon)[0] >= margin - 1e-9, (t[i], support)
        if support != "double":  # single support: at the stance sole centre
            assert np.allclose(zmp[i], plan.feet_at(t[i])[support][:2])
    final = plan.final_feet()
    assert np.allclose(zmp[0], [0.0, 0.0])
    assert np.allclose(zmp[-1], 0.5 * (np.array(final["left"][:2]) + np.array(final["right"][:2])))
    # no jumps: per tick at most the quintic's peak slope (1.875) across the longest move
    centres = [np.zeros(2)] + [np.array(feet_after(plan, k)["right" if s.side == "left" else "left"][:2])
                               for k, s in enumerate(plan.steps)]
    longest = max(np.linalg.norm(b - a) for a, b in itertools.pairwise(centres))
    ds = min(s.t_lift - (plan.steps[k - 1].t_land if k else s.t_lift / 2)
             for k, s in enumerate(plan.steps))
    assert np.max(np.linalg.norm(np.diff(zmp, axis=0), axis=1)) <= 1.875 * longest * 0.001 / ds + 1e-9


def test_zmp_margin_too_large_is_an_error():
    plan = plan_quiet(StepCommand(2, step_length=0.03))
    with pytest.raises(WalkingError, match="margin"):
        zmp_reference(plan, 0.001, 0.04)  # more than half the sole width (0.0365)


# ---------------------------------------------------------------- preview control


def test_cart_table_is_the_exact_discretisation():
    dt = 0.005
    Ac = np.array([[0, 1, 0], [0, 0, 1], [0, 0, 0.0]])
    M = expm(np.block([[Ac, np.array([[0], [0], [1.0]])], [np.zeros((1, 4))]]) * dt)
    A, Bm, C = cart_table(ZC, dt)
    assert np.allclose(A, M[:3, :3]) and np.allclose(Bm, M[:3, 3])
    assert np.allclose(C, [1, 0, -ZC / 9.81])


def test_riccati_solution_satisfies_the_dare():
    g = PreviewController(ZC, 0.001).gains()
    A, Bm, P = g.A_aug, g.B_aug, g.P
    S = g.R + Bm.T @ P @ Bm
    residual = A.T @ P @ A - A.T @ P @ Bm @ np.linalg.solve(S, Bm.T @ P @ A) + g.Q - P
    assert np.max(np.abs(residual)) < 1e-9 * np.max(np.abs(P))
    assert np.all(np.linalg.eigvalsh(0.5 * (P + P.T)) > -1e-6 * np.max(np.abs(P)))
    assert g.Gp[0] == pytest.approx(-g.Gi)  # Kajita's G_d(1) = -G_I
    assert abs(g.Gp[-1]) < 1e-4 * abs(g.Gp[0])  # the preview gains have died out over 1.6 s


def cart_table_zmp(com: np.ndarray, dt: float) -> np.ndarray:
    """ZMP of the cart-table from the CoM alone (central finite differences)."""
    acc = (com[2:] - 2 * com[1:-1] + com[:-2]) / dt**2
    return com[1:-1] - ZC / 9.81 * acc


@pytest.mark.parametrize(("transition", "bound"), [("smooth", 0.5e-3), ("linear", 1.0e-3)])
def test_preview_com_realises_the_zmp_reference(transition, bound):
    plan = plan_quiet(StepCommand(12, step_length=0.05, step_time=0.5))
    dt = 0.001
    _t, ref = zmp_reference(plan, dt, transition=transition)
    com, vel, _acc = PreviewController(ZC, dt).com_trajectory(ref, ref[0])
    error = np.linalg.norm(cart_table_zmp(com, dt) - ref[1:-1], axis=1)
    rms = float(np.sqrt(np.mean(error**2)))
    assert rms < bound  # measured: 0.20 mm smooth, 0.41 mm linear
    assert np.allclose(np.gradient(com, dt, axis=0)[1:-1], vel[1:-1], atol=2e-4)
    lag = PreviewController(ZC, dt, horizon=0.05).com_trajectory(ref, ref[0])[0]
    rms_short = np.sqrt(np.mean(np.sum((cart_table_zmp(lag, dt) - ref[1:-1]) ** 2, axis=1)))
    assert rms_short > 5 * rms  # the preview is what makes the tracking good


def test_constant_reference_com_converges_at_rest():
    n = 4000
    ref = np.tile([0.03, -0.02], (n, 1))
    com, vel, acc = PreviewController(ZC, 0.001).com_trajectory(ref, np.array([0.0, 0.01]))
    assert np.allclose(com[-1], ref[-1], atol=1e-5)
    assert np.allclose(vel[-1], 0.0, atol=1e-4) and np.allclose(acc[-1], 0.0, atol=1e-3)


def test_time_symmetric_reference_gives_time_symmetric_com():
    dt = 0.002
    t = np.arange(0.0, 8.0 + dt / 2, dt)
    ref = np.stack([0.04 * np.exp(-(((t - 4.0) / 0.4) ** 2)), np.zeros_like(t)], axis=1)
    com = PreviewController(ZC, dt).com_trajectory(ref, np.zeros(2))[0]
    assert np.max(np.abs(com[:, 0] - com[::-1, 0])) < 2e-4
    assert np.max(np.abs(com[:, 1])) == 0.0
    mirrored = PreviewController(ZC, dt).com_trajectory(-ref, np.zeros(2))[0]
    assert np.allclose(mirrored, -com)


def test_a_long_plan_sees_only_its_preview_window():
    """Tick k of the preview servo sees the reference up to k + the horizon and no further: a
    long plan (20 000 ticks, its feed-forward computed for every tick at once) and its first
    3000 ticks give the same CoM wherever the shorter plan's preview has not run out."""
    pc = PreviewController(ZC, 0.001)
    ref = np.cumsum(np.random.default_rng(0).normal(0, 1e-4, (20000, 2)), axis=0)
    whole = pc.com_trajectory(ref, ref[0])
    short = pc.com_trajectory(ref[:3000], ref[0])
    keep = 3000 - pc.n_preview
    for long_part, short_part in zip(whole, short, strict=True):
        assert long_part.shape == (20000, 2)
        np.testing.assert_allclose(long_part[:keep], short_part[:keep], rtol=0, atol=1e-12)
    assert np.max(np.abs(whole[0][keep:3000] - short[0][keep:3000])) > 1e-9  # it does look ahead


def test_dcm_of_the_convergent_lip_motion_stays_at_the_zmp():
    w = omega(ZC)
    assert w == pytest.approx(math.sqrt(9.81 / ZC))
    p, c0 = 0.01, 0.05
    v0 = -w * (c0 - p)  # on the stable manifold
    for t in (0.0, 0.1, 0.5):
        c = p + (c0 - p) * math.cosh(w * t) + v0 / w * math.sinh(w * t)
        v = (c0 - p) * w * math.sinh(w * t) + v0 * math.cosh(w * t)
        assert float(dcm(c, v, w)) == pytest.approx(p, abs=1e-12)


def test_preview_validation():
    with pytest.raises(WalkingError, match="com_height"):
        PreviewController(0.0, 0.001)
    with pytest.raises(WalkingError, match="zmp_ref"):
        PreviewController(ZC, 0.001).com_trajectory(np.full((10, 2), np.nan), np.zeros(2))
    with pytest.raises(WalkingError, match="initial_com"):
        PreviewController(ZC, 0.001).com_trajectory(np.zeros((10, 2)), np.zeros(3))


# ---------------------------------------------------------------- swing foot


def test_swing_boundary_conditions_height_and_monotone_x():
    swing = swing_trajectory((0.0, 0.06, 0.0), (0.1, 0.07, 0.2), 1.0, 1.4, 0.02)
    h = 1e-5
    for t in (1.0, 1.4):
        p, v, a = swing.evaluate(np.array([t - h, t, t + h]))
        assert np.all(v[1] == 0.0) and np.all(a[1] == 0.0)
        assert np.allclose(v, 0.0, atol=1e-7) and np.allclose(a, 0.0, atol=1e-2)
        assert np.max(np.abs(p[2] - p[0])) < 1e-6  # finite differences: no velocity at the ends
    inner = swing.evaluate(1.0 + 1e-3)[0]
    assert inner[2] < 1e-6 and inner[0] < 1e-6  # leaves the floor gently
    t = np.linspace(0.9, 1.5, 6001)
    pos, vel, acc = swing.evaluate(t)
    assert pos[:, 2].max() == pytest.approx(0.02, rel=1e-6)
    assert t[np.argmax(pos[:, 2])] == pytest.approx(1.2, abs=1e-4)
    assert np.all(pos[:, 2] >= 0.0) and np.all(np.diff(pos[:, 0]) >= 0.0)
    assert np.allclose(pos[0], [0, 0.06, 0, 0]) and np.allclose(pos[-1], [0.1, 0.07, 0, 0.2])
    dt = t[1] - t[0]
    assert np.allclose(np.gradient(pos, dt, axis=0)[1:-1], vel[1:-1], atol=2e-3)
    assert np.allclose(np.gradient(vel, dt, axis=0)[1:-1], acc[1:-1], atol=0.05)


def test_swing_turns_along_the_shortest_angle():
    swing = swing_trajectory((0.0, 0.0, 3.0), (0.0, 0.0, -3.0), 0.0, 1.0, 0.01)
    yaw = swing.evaluate(np.linspace(0, 1, 11))[0][:, 3]
    assert np.all(np.diff(yaw) >= 0.0) and yaw[-1] == pytest.approx(2 * math.pi - 3.0)
    with pytest.raises(WalkingError, match="t_land"):
        swing_trajectory((0, 0, 0), (0, 0, 0), 1.0, 1.0, 0.01)


# ---------------------------------------------------------------- the pattern


@pytest.fixture(scope="module")
def pattern() -> WalkPattern:
    plan = plan_footsteps(StepCommand(6, step_length=0.05, turn=0.1))
    return WalkPattern(plan, ZC, 0.001, swing_height=0.02)


def test_pattern_has_no_jumps_between_ticks(pattern):
    dt = pattern.dt
    assert np.max(np.linalg.norm(np.diff(pattern.com, axis=0), axis=1)) < 0.5e-3
    assert np.max(np.linalg.norm(np.diff(pattern.com_vel, axis=0), axis=1)) < 5e-3
    for side in ("left", "right"):
        step = np.linalg.norm(np.diff(pattern.foot_pos[side], axis=0), axis=1)
        assert step.max() < 0.6e-3  # well below a swing's peak speed of ~0.3 m/s
        assert np.max(np.abs(np.diff(pattern.foot_yaw[side]))) < 1e-3
        fd = np.gradient(pattern.foot_pos[side], dt, axis=0)
        assert np.max(np.abs(fd[1:-1] - pattern.foot_vel[side][1:-1])) < 0.02
    assert np.max(np.abs(np.gradient(pattern.com, dt, axis=0)[1:-1] - pattern.com_vel[1:-1])) < 1e-4


def test_pattern_phases_and_feet(pattern):
    plan = pattern.plan
    for step in plan.steps:
        stance = "right" if step.side == "left" else "left"
        mid = pattern.sample(0.5 * (step.t_lift + step.t_land))
        assert mid.support == stance and mid.stance == stance
        assert mid.feet[step.side].pos[2] > 0.015 and mid.feet[stance].pos[2] == 0.0
        assert np.all(mid.feet[stance].vel == 0.0)
        before = pattern.sample(step.t_lift - 0.03)
        assert before.support == "double" and before.stance == stance
        after = pattern.sample(step.t_land + 0.001)
        pos, yaw, vel, rate = after.feet[step.side]
        assert np.allclose(pos, [step.x, step.y, 0.0]) and wrap(yaw - step.yaw) == pytest.approx(0.0)
        assert np.allclose(vel, 0.0) and rate == 0.0
        assert np.allclose(plan.feet_at(mid.t)[step.side][:2], mid.feet[step.side].pos[:2])
    end = pattern.sample(pattern.t_end + 5.0)
    assert end.t == pattern.t_end and end.support == "double"
    final = plan.final_feet()
    centre = 0.5 * (np.array(final["left"][:2]) + np.array(final["right"][:2]))
    assert np.allclose(end.com, centre, atol=2e-4) and np.linalg.norm(end.com_vel) < 2e-3


def test_pattern_sample_reuses_its_buffers(pattern):
    a = pattern.sample(1.0)
    com = a.com
    b = pattern.sample(2.0047)
    assert a is b and b.com is com  # one object, overwritten in place
    i = pattern.index(2.0047)
    assert i == round((2.0047 - pattern.t_start) / pattern.dt)
    assert np.array_equal(b.com, pattern.com[i]) and np.array_equal(b.zmp, pattern.zmp[i])
    assert np.array_equal(b.feet["left"].pos, pattern.foot_pos["left"][i])
    assert pattern.sample(-3.0).t == pattern.t_start
    assert np.allclose(pattern.sample(0.0).com, 0.0) and np.allclose(pattern.sample(0.0).com_vel, 0.0)

"""How much larger a forward push one recovery step could catch than the ankle alone, on the
linear inverted pendulum with the robot's own numbers: the bound that decides whether
`--step-recovery` (issue 13) can reach its target (1.5 × the standing limit) on this plant.

    python experiments/step_recovery_bound.py [--standing-limit 2.30]

The model (Pratt et al. 2006, Englsberger et al. 2015): the capture point (DCM)
ξ = c + ċ/ω, ω = √(g/z_c), moves as ξ̇ = ω (ξ − p) with the ZMP p inside the support. A
short push J at rest gives ξ₀ ≈ J / (m ω) ahead of the CoM. The ankle alone holds the push iff
ξ₀ ≤ p_edge, the farthest forward ZMP: so p_edge = J_stand / (m ω), calibrated on the
measured standing limit (README, experiments/stand_pushes.py). With the ZMP at that edge until
a foot lands L ahead at time T after the push, the gap ξ − p_edge grows as e^{ωT} and the new
support reaches p_edge + L, so a step captures iff

    ξ₀ ≤ p_edge + L e^{−ωT},   i.e.   J / J_stand ≤ 1 + L e^{−ωT} / p_edge.

Optimistic on every count: the ZMP at the edge from the instant of the push, the weight off
the swing foot in the least time the lateral ZMP allows (the lateral DCM moved onto the stance
sole centre with the ZMP at the other foot's outer sensor line: t_off = ln(1 + (w/2) / (w/2 +
s_y)) / ω), one step enough. What is left of T for the swing is compared with the servos' own
time scales on the plant (MuJoCo model): the position servo's time constant (kv + d) / kp (its
velocity gain kv and the joint's passive damping d) and the speed a joint saturated at its
peak torque reaches against the passive damping, τ_max / d, capped by the velocity register
(the servo's own kv is inside the torque limit, so it does not slow a saturated joint). A numerical
integration of the LIPM checks the closed form.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from _common import log, save

from wbc.model.kinematics import Kinematics
from wbc.model.robot import load_robot
from wbc.sim.scene import build_scene
from wbc.walking.footsteps import StepBounds

G = 9.81


def capture_ratio(L: float, T: float, omega: float, p_edge: float) -> float:
    """Largest push a step landing L [m] ahead at T [s] catches, over the ankle's."""
    return 1.0 + L * math.exp(-omega * T) / p_edge


def latest_touchdown(ratio: float, L: float, omega: float, p_edge: float) -> float:
    """Latest touch-down [s] after the push at which a step L ahead catches ``ratio`` × the
    standing limit (negative: none does)."""
    return math.log(L / ((ratio - 1.0) * p_edge)) / omega


def lipm_captured(xi0: float, L: float, T: float, omega: float, p_edge: float,
                  dt: float = 1e-5) -> bool:
    """Integrate ξ̇ = ω (ξ − p) with p at the front edge, the step at T: does ξ stay within the
    new support's edge after touch-down (the ZMP can then hold it)?"""
    xi = xi0
    for _ in range(round(T / dt)):
        xi += dt * omega * (xi - p_edge)
    return xi <= p_edge + L


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--standing-limit", type=float, default=2.30,
                    help="largest short forward push [N s] the ankle holds (default: measured)")
    args = ap.parse_args()
    robot = load_robot("hoap3")
    kin = Kinematics(robot)
    kin.update(robot.posture("stance"))
    z_c = float(kin.com()[2])
    omega = math.sqrt(G / z_c)
    m = robot.total_mass
    p_edge = args.standing_limit / (m * omega)
    bounds = StepBounds.from_robot(robot)
    L = bounds.max_forward
    model = build_scene(robot).compile()
    hip = robot.joint_index("l_hip_pitch")
    joint = model.joint(robot.joint_names[hip])
    damping = float(model.dof_damping[joint.dofadr[0]])
    actuator = next(i for i in range(model.nu) if model.actuator_trnid[i, 0] == joint.id)
    kp = float(model.actuator_gainprm[actuator, 0])
    kv = -float(model.actuator_biasprm[actuator, 2])
    speed_cap = min(float(robot.effort_limit[hip]) / damping, float(robot.velocity_limit[hip]))
    half_width = bounds.nominal_width / 2
    s_y = float(np.max(np.abs(robot.feet["left"].sensor_xy[:, 1])))
    t_off = math.log(1.0 + half_width / (half_width + s_y)) / omega
    t_needed = latest_touchdown(1.5, L, omega, p_edge)
    for ratio, ok in ((1.49, True), (1.51, False)):
        assert lipm_captured(ratio * p_edge, L, t_needed, omega, p_edge) is ok, \
            "the closed form and the integrated LIPM disagree"
    by_touchdown = {f"{T:.1f}": capture_ratio(L, T, omega, p_edge) for T in (0.2, 0.3, 0.4, 0.5)}
    result = {
        "com_height_m": z_c, "omega_1_s": omega, "mass_kg": m,
        "standing_limit_Ns": args.standing_limit, "zmp_edge_m": p_edge, "step_max_forward_m": L,
        "touchdown_for_1.5x_s": t_needed, "weight_off_min_s": t_off,
        "swing_budget_for_1.5x_s": t_needed - t_off,
        "servo_time_constant_s": (kv + damping) / kp, "hip_speed_cap_rad_s": speed_cap,
        "ratio_by_touchdown_s": by_touchdown,
    }
    path = save("step_recovery_bound", result)
    log(f"CoM height {z_c:.3f} m, omega {omega:.2f} 1/s, ZMP edge {p_edge * 1000:.1f} mm "
        f"(from {args.standing_limit} N s), a step lands at most {L} m ahead")
    log(f"1.5 x the standing limit needs touch-down within {t_needed * 1000:.0f} ms of the push; "
        f"the weight is off the swing foot after {t_off * 1000:.0f} ms at best: "
        f"{(t_needed - t_off) * 1000:.0f} ms left to lift, swing and land")
    log(f"the plant's hip servo: time constant {(kv + damping) / kp * 1000:.0f} ms ((kv {kv} + d "
        f"{damping}) / kp {kp}), speed cap {result['hip_speed_cap_rad_s']:.2f} rad/s at its "
        f"{robot.effort_limit[hip]} N m")
    log("one step landing that far ahead at T after the push catches (x the standing limit): "
        + ", ".join(f"T {k} s: {v:.2f}" for k, v in by_touchdown.items()))
    log(f"wrote {path}")

if __name__ == "__main__":
    main()

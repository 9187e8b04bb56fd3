"""Static accuracy of the servo-sag compensation against the simulation's sag, and why the
measured-force variant failed.

1. Command the stance plus the compensation's offsets (none / model forces / the sensors'
   normal forces after settling) and let the simulated robot settle: how far do the encoders
   end from the stance (the commanded posture)?
2. The settled robot's feet wrenches, from the servo torques k (q_ref − q) of each leg
   (``SagCompensation.foot_wrenches``), against the sole sensors: the normal forces agree; the
   tangential squeeze and the moments are what the sensors cannot see.

    python experiments/sag_accuracy.py    # ≈ 10 s
"""

from __future__ import annotations

import numpy as np
from _common import fmt, log, save, table

from wbc.controller.sag import SagCompensation
from wbc.model import Kinematics, load_robot
from wbc.model.robot import SIDES
from wbc.sim.mujoco_backend import MujocoRobot


def settle(robot, offset: str | None) -> np.ndarray:
    sim = MujocoRobot(robot)
    sim.reset()
    q0 = robot.posture()
    kin = Kinematics(robot)
    kin.update(q0)
    cmd = q0
    if offset == "model":
        cmd = q0 + SagCompensation(robot, robot.servo_stiffness).update(kin, None)
    elif offset == "measured":
        sim.command(q0)
        sim.run(1.5)  # the sensors' forces of the robot settled without compensation
        forces = sim.read().forces
        cmd = q0 + SagCompensation(robot, robot.servo_stiffness, forces="measured").update(kin, forces)
    sim.command(cmd)
    sim.run(2.0)
    return sim.read().q - q0


def main() -> None:
    robot = load_robot("hoap3")
    legs, arms = slice(0, 12), slice(16, 28)
    rows, results = [], []
    for label, offset in (("none", None), ("model forces (default)", "model"),
                          ("measured normal forces", "measured")):
        err = settle(robot, offset)
        worst = int(np.argmax(np.abs(err)))
        res = {"offset": label, "legs_max_mrad": 1e3 * float(np.abs(err[legs]).max()),
               "arms_max_mrad": 1e3 * float(np.abs(err[arms]).max()),
               "waist_mrad": 1e3 * float(err[robot.joint_index("waist_pitch")]),
               "worst_joint": robot.joint_names[worst]}
        results.append(res)
        log(f"{label}: legs {res['legs_max_mrad']:.2f} mrad")
        rows.append([label, fmt(res["legs_max_mrad"], 2), fmt(res["arms_max_mrad"], 2),
                     fmt(res["waist_mrad"], 2), res["worst_joint"]])
    print(table(["compensation", "legs max |q − q_cmd| [mrad]", "arms [mrad]", "waist [mrad]",
                 "worst joint"], rows))

    sim = MujocoRobot(robot)
    sim.reset()
    sim.settle(1.5)
    state = sim.read()
    kin = Kinematics(robot)
    kin.update(state.q)
    sag = SagCompensation(robot, robot.servo_stiffness)
    wrenches = sag.foot_wrenches(kin, robot.servo_stiffness * (sim.q_ref - state.q))
    rows = []
    for side in SIDES:
        R, _ = kin.world_pose(robot.feet[side].sole_frame)
        f = R.T @ wrenches[side][:3]
        m = R.T @ wrenches[side][3:]
        rows.append([side, fmt(float(state.forces[side].sum()), 2), fmt(f[2], 2), fmt(f[0], 2),
                     fmt(f[1], 2), fmt(m[0], 3), fmt(m[1], 3), fmt(m[2], 3)])
        results.append({"foot": side, "sensors_N": float(state.forces[side].sum()),
                        "wrench_sole_frame": [*f.tolist(), *m.tolist()]})
    print()
    print(table(["foot", "sensors ΣW [N]", "from servo torques: normal [N]", "f_x [N]", "f_y [N]",
                 "m_x [N m]", "m_y [N m]", "m_z [N m]"], rows))
    log(f"wrote {save('sag_accuracy', results)}")


if __name__ == "__main__":
    main()

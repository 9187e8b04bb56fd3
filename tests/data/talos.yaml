# wbc robot configuration for Talos (PAL Robotics), to run the same API on a second humanoid.
# `model` is relative to example-robot-data's `robots` directory, which the test locates at run
# time (robot_from_config(config, base_dir=<that directory>)); Pinocchio builds the kinematic and
# inertial model only, so the URDF's meshes are never opened.
name: talos
model: talos_data/robots/talos_reduced.urdf
feet:
  left:
    sole: left_sole_link
    # [x, y] in the sole frame: the corners of the 0.21 x 0.13 m foot box of talos_reduced_box.urdf
    sensors: [[0.105, -0.065], [0.105, 0.065], [-0.105, -0.065], [-0.105, 0.065]]
  right:
    sole: right_sole_link
    sensors: [[0.105, -0.065], [0.105, 0.065], [-0.105, -0.065], [-0.105, 0.065]]
sole_size: [0.21, 0.13]
imu: imu_link
torso: torso_2_link
controlled_joints: [
  leg_left_1_joint, leg_left_2_joint, leg_left_3_joint, leg_left_4_joint, leg_left_5_joint, leg_left_6_joint,
  leg_right_1_joint, leg_right_2_joint, leg_right_3_joint, leg_right_4_joint, leg_right_5_joint, leg_right_6_joint,
  torso_1_joint, torso_2_joint]
# the others (arms, grippers, head) are locked at this posture: talos.srdf's half_sitting
locked_posture: half_sitting
default_posture: half_sitting
postures:
  half_sitting:
    arm_left_1_joint: 0.25847
    arm_left_2_joint: 0.173046
    arm_left_3_joint: -0.0002
    arm_left_4_joint: -0.525366
    arm_left_5_joint: 0.0
    arm_left_6_joint: 0.0
    arm_left_7_joint: 0.1
    arm_right_1_joint: -0.25847
    arm_right_2_joint: -0.173046
    arm_right_3_joint: 0.0002
    arm_right_4_joint: -0.525366
    arm_right_5_joint: 0.0
    arm_right_6_joint: 0.0
    arm_right_7_joint: 0.1
    head_1_joint: 0.0
    head_2_joint: 0.0
    leg_left_1_joint: 0.0
    leg_left_2_joint: 0.0
    leg_left_3_joint: -0.411354
    leg_left_4_joint: 0.859395
    leg_left_5_joint: -0.448041
    leg_left_6_joint: -0.001708
    leg_right_1_joint: 0.0
    leg_right_2_joint: 0.0
    leg_right_3_joint: -0.411354
    leg_right_4_joint: 0.859395
    leg_right_5_joint: -0.448041
    leg_right_6_joint: -0.001708
    torso_1_joint: 0.0
    torso_2_joint: 0.006761
velocity_limit: 1.0

# wbc robot configuration for HOAP-3: what the controller needs beyond the kinematic model.
# The model itself (joints, masses, frames, sites, stance keyframe, servos) is hoap3.xml.
name: hoap3
model: hoap3.xml
feet:
  left:
    sole: l_sole
    sensors: [l_fsr_ch0_right_front, l_fsr_ch1_left_front, l_fsr_ch2_right_back, l_fsr_ch3_left_back]
  right:
    sole: r_sole
    sensors: [r_fsr_ch0_right_front, r_fsr_ch1_left_front, r_fsr_ch2_right_back, r_fsr_ch3_left_back]
sole_size: [0.108, 0.073]        # [m] length (x) and width (y) of each sole rectangle
imu: imu
torso: torso                     # the body pushed in the experiments and watched for falls
# [rad/s] the manual's velocity-limit register (57 pulse/ms at 209 pulse/deg) for the DC joints;
# ASSUMPTION: the RC-servo joints (neck, wrists, grippers), which have no published figure, get the same.
velocity_limit: 4.76
# The paper's joint-limit task runs over the 22 leg and arm joints (not the waist, neck or grippers).
joint_limit_task_joints: [
  l_hip_yaw, l_hip_roll, l_hip_pitch, l_knee, l_ankle_pitch, l_ankle_roll,
  r_hip_yaw, r_hip_roll, r_hip_pitch, r_knee, r_ankle_pitch, r_ankle_roll,
  l_shoulder_pitch, l_shoulder_roll, l_shoulder_yaw, l_elbow, l_wrist_yaw,
  r_shoulder_pitch, r_shoulder_roll, r_shoulder_yaw, r_elbow, r_wrist_yaw]
default_posture: stance          # a keyframe of hoap3.xml
# [N m/rad] proportional gains of the joint servos, for the servo-sag compensation. They match
# the position actuators of hoap3.xml (a test checks it); on the real robot they are identified.
servo_stiffness: {default: 50.0, neck_yaw: 5.0, neck_pitch: 5.0, neck_roll: 5.0,
                  l_wrist_yaw: 5.0, l_gripper: 5.0, r_wrist_yaw: 5.0, r_gripper: 5.0}

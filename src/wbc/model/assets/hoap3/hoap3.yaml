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
# How the simulated HOAP-3 departs from the ideal plant (wbc.sim.plant.PlantProfile; used by the
# simulation only, never by the controller). A configuration without this section simulates the
# ideal plant (no delay, exact sensors, the controller's own model). See docs/model.md.
plant:
  # [ticks] ASSUMPTION: one 1 ms tick to compute the command, one to send it to the servo boards.
  command_delay: 2
  # [rad] the manual's 209 encoder pulses per degree: pi/180/209 (RMS quantisation error 2.4e-5 rad).
  encoder_resolution: 8.350857665044639e-05
  # [N] per channel, ASSUMPTION: ~3 % of the ~10.8 N each of the 8 sensors carries at the stance.
  force_noise_std: 0.3
  # [s] ASSUMPTION: the load cells' amplifier and anti-alias filter as a first-order lag with an
  # 80 Hz cut-off (tau = 1/(2 pi 80 Hz) = 2 ms), below the 500 Hz Nyquist rate of the 1 kHz loop.
  force_lag: 0.002
  # [N] per channel, drawn once per run, ASSUMPTION: what is left of the zero-offset calibration
  # done with the foot in the air (drift, the sole's preload): ~2 % of a sensor's stance load.
  force_bias_std: 0.2
  # [fraction] ASSUMPTION: link masses within +-5 % and CoMs within 5 % of their offset (at least
  # 0.5 mm) of the manual's mass sheet, inertia scaled with the mass (definition: wbc.sim.plant).
  model_error: 0.05

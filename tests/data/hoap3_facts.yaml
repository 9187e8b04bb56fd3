# HOAP-3 facts the model tests (tests/test_model_hoap3.py) compare against: our test data.
# Written from the project's HOAP-3 facts sheet (the manual's link lengths, joint ranges, peak
# torques and speeds, its mass-property sheet, the sole and force-sensor figure), keeping only
# what the tests check, with the sheet's numbers unchanged. Units: m, kg, kg m^2, rad, N m, rad/s;
# every vector in world axes at the zero pose (x forward, y left, z up); world origin on the
# ground midway between the sole centres; the root link is the pelvis.
format: wbc-test-facts/1
conventions:
  root_origin_in_world_at_zero_pose: [0.021, 0.0, 0.305]
summary: {total_mass_from_manual_table: 8.8024, total_mass_with_assumed_fingers: 8.8224, height_zero_pose: 0.603}
root:
  name: pelvis
  mass: 0.417
  com: [-0.0322707, 0.000329172, 0.0111375]
  inertia: {ixx: 0.000660777, iyy: 0.000170178, izz: 0.000642117, ixy: -4.93444e-06, ixz: 6.74647e-06,
    iyz: 1.51777e-06}
joints:
- name: l_hip_yaw
  index: 0
  parent: root
  origin: [-0.035, 0.039, -0.055]
  position_zero_pose: [-0.014, 0.039, 0.25]
  axis: [0.0, 0.0, 1.0]
  limits: [-0.523598776, 1.57079633]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: l_hip_yaw_link
    mass: 0.0587
    com: [0.00225088, 0.00300449, 0.0335846]
    inertia: {ixx: 4.32083e-05, iyy: 5.98222e-05, izz: 2.95769e-05, ixy: 3.85905e-07, ixz: 2.91155e-06,
      iyz: -5.71594e-06}
- name: l_hip_roll
  index: 1
  parent: l_hip_yaw
  origin: [0.0, 0.0, 0.0]
  position_zero_pose: [-0.014, 0.039, 0.25]
  axis: [1.0, 0.0, 0.0]
  limits: [-0.34906585, 0.523598776]
  effort: {peak: 4.5}
  velocity: 4.76
  link:
    name: l_hip_roll_link
    mass: 0.21
    com: [0.00238665, 0.00124723, -0.00271179]
    inertia: {ixx: 5.45564e-05, iyy: 5.85697e-05, izz: 6.93238e-05, ixy: 6.18331e-07, ixz: 4.43105e-07,
      iyz: -5.11967e-07}
- name: l_hip_pitch
  index: 2
  parent: l_hip_roll
  origin: [0.0, 0.0, 0.0]
  position_zero_pose: [-0.014, 0.039, 0.25]
  axis: [0.0, 1.0, 0.0]
  limits: [-1.41371669, 1.22173048]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: l_hip_pitch_link
    mass: 0.519
    com: [0.00627642, 0.003315019999, -0.0699224]
    inertia: {ixx: 0.000714361, iyy: 0.000669044, izz: 0.000333124, ixy: 2.11288e-05, ixz: -1.04299e-05,
      iyz: -2.93471e-05}
- name: l_knee
  index: 3
  parent: l_hip_pitch
  origin: [0.0, 0.0, -0.105]
  position_zero_pose: [-0.014, 0.039, 0.145]
  axis: [0.0, 1.0, 0.0]
  limits: [0.0, 2.25147474]
  effort: {peak: 4.5}
  velocity: 4.76
  link:
    name: l_knee_link
    mass: 0.328
    com: [0.00537031, 0.004877729999, -0.0508386]
    inertia: {ixx: 0.000331772, iyy: 0.000273517, izz: 0.000210989, ixy: 8.60718e-06, ixz: -2.62826e-05,
      iyz: 1.58357e-05}
- name: l_ankle_pitch
  index: 4
  parent: l_knee
  origin: [0.0, 0.0, -0.105]
  position_zero_pose: [-0.014, 0.039, 0.04]
  axis: [0.0, 1.0, 0.0]
  limits: [-1.04719755, 1.04719755]
  effort: {peak: 4.5}
  velocity: 4.76
  link:
    name: l_ankle_pitch_link
    mass: 0.195
    com: [0.00369219, 0.00119731, 0.00292057]
    inertia: {ixx: 5.3146e-05, iyy: 5.26905e-05, izz: 6.35542e-05, ixy: 8.92463e-07, ixz: 2.67585e-07,
      iyz: 8.6738e-07}
- name: l_ankle_roll
  index: 5
  parent: l_ankle_pitch
  origin: [0.0, 0.0, 0.0]
  position_zero_pose: [-0.014, 0.039, 0.04]
  axis: [1.0, 0.0, 0.0]
  limits: [-0.41887902, 0.41887902]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: l_ankle_roll_link
    mass: 0.154
    com: [0.00827642, 0.0033462, -0.0292236]
    inertia: {ixx: 8.19287e-05, iyy: 0.00017831, izz: 0.000219156, ixy: -2.84694e-06, ixz: 1.63411e-05,
      iyz: 2.72205e-06}
- name: r_hip_yaw
  index: 6
  parent: root
  origin: [-0.035, -0.039, -0.055]
  position_zero_pose: [-0.014, -0.039, 0.25]
  axis: [0.0, 0.0, 1.0]
  limits: [-1.57079633, 0.523598776]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: r_hip_yaw_link
    mass: 0.0587
    com: [0.0022399, -0.003015, 0.0335846]
    inertia: {ixx: 4.32046e-05, iyy: 5.98251e-05, izz: 2.95761e-05, ixy: -4.07692e-07, ixz: 2.93763e-06,
      iyz: 5.70458e-06}
- name: r_hip_roll
  index: 7
  parent: r_hip_yaw
  origin: [0.0, 0.0, 0.0]
  position_zero_pose: [-0.014, -0.039, 0.25]
  axis: [1.0, 0.0, 0.0]
  limits: [-0.523598776, 0.34906585]
  effort: {peak: 4.5}
  velocity: 4.76
  link:
    name: r_hip_roll_link
    mass: 0.21
    com: [0.0023778, -0.00113482, -0.00272697]
    inertia: {ixx: 5.47365e-05, iyy: 5.87096e-05, izz: 6.94143e-05, ixy: -5.13879e-07, ixz: 4.50011e-07,
      iyz: 8.93597e-07}
- name: r_hip_pitch
  index: 8
  parent: r_hip_roll
  origin: [0.0, 0.0, 0.0]
  position_zero_pose: [-0.014, -0.039, 0.25]
  axis: [0.0, 1.0, 0.0]
  limits: [-1.41371669, 1.22173048]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: r_hip_pitch_link
    mass: 0.519
    com: [0.00616508, -0.003263920001, -0.0698208]
    inertia: {ixx: 0.000715435, iyy: 0.000669659, izz: 0.000333437, ixy: -1.85334e-05, ixz: -1.0466e-05,
      iyz: 2.86176e-05}
- name: r_knee
  index: 9
  parent: r_hip_pitch
  origin: [0.0, 0.0, -0.105]
  position_zero_pose: [-0.014, -0.039, 0.145]
  axis: [0.0, 1.0, 0.0]
  limits: [0.0, 2.25147474]
  effort: {peak: 4.5}
  velocity: 4.76
  link:
    name: r_knee_link
    mass: 0.328
    com: [0.00536785, -0.004697500001, -0.0508521]
    inertia: {ixx: 0.000334738, iyy: 0.000273483, izz: 0.000214004, ixy: -9.48167e-06, ixz: -2.63054e-05,
      iyz: -1.52711e-05}
- name: r_ankle_pitch
  index: 10
  parent: r_knee
  origin: [0.0, 0.0, -0.105]
  position_zero_pose: [-0.014, -0.039, 0.04]
  axis: [0.0, 1.0, 0.0]
  limits: [-1.04719755, 1.04719755]
  effort: {peak: 4.5}
  velocity: 4.76
  link:
    name: r_ankle_pitch_link
    mass: 0.195
    com: [0.00366853, -0.00133746, 0.00293669]
    inertia: {ixx: 5.2975e-05, iyy: 5.27906e-05, izz: 6.35459e-05, ixy: -9.54911e-07, ixz: 2.9698e-07,
      iyz: -5.8574e-07}
- name: r_ankle_roll
  index: 11
  parent: r_ankle_pitch
  origin: [0.0, 0.0, 0.0]
  position_zero_pose: [-0.014, -0.039, 0.04]
  axis: [1.0, 0.0, 0.0]
  limits: [-0.41887902, 0.41887902]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: r_ankle_roll_link
    mass: 0.154
    com: [0.00827642, -0.00324167, -0.0292236]
    inertia: {ixx: 8.20349e-05, iyy: 0.00017831, izz: 0.000219262, ixy: 3.47988e-06, ixz: 1.63411e-05,
      iyz: -3.30179e-06}
- name: waist_pitch
  index: 12
  parent: root
  origin: [0.0, 0.0, 0.0]
  position_zero_pose: [0.021, 0.0, 0.305]
  axis: [0.0, 1.0, 0.0]
  limits: [0.0, 1.55334303]
  effort: {peak: 4.5}
  velocity: 4.76
  link:
    name: torso
    mass: 3.26
    com: [-0.049489, 0.000892912, 0.0841741]
    inertia: {ixx: 0.0121947, iyy: 0.0175644, izz: 0.0156708, ixy: 0.000295479, ixz: 0.000684001, iyz: 0.000145795}
- name: neck_yaw
  index: 13
  parent: waist_pitch
  origin: [-0.035, 0.0, 0.125]
  position_zero_pose: [-0.014, 0.0, 0.43]
  axis: [0.0, 0.0, 1.0]
  limits: [-1.04719755, 1.04719755]
  effort: {peak: 1.12}
  velocity: null
  link:
    name: neck_yaw_link
    mass: 0.071
    com: [0.00539731, -0.00158067, 0.0564034]
    inertia: {ixx: 6.90569e-05, iyy: 6.41244e-05, izz: 3.33541e-05, ixy: 1.08546e-06, ixz: -9.83691e-06,
      iyz: 5.08942e-06}
- name: neck_pitch
  index: 14
  parent: neck_yaw
  origin: [0.015, 0.0, 0.103]
  position_zero_pose: [0.001, 0.0, 0.533]
  axis: [0.0, 1.0, 0.0]
  limits: [-0.261799388, 0.785398163]
  effort: {peak: 1.12}
  velocity: null
  link:
    name: neck_pitch_link
    mass: 0.0
    com: [0.0, 0.0, 0.0]
    inertia: {ixx: 0.0, iyy: 0.0, izz: 0.0, ixy: 0.0, ixz: 0.0, iyz: 0.0}
- name: neck_roll
  index: 15
  parent: neck_pitch
  origin: [0.0, 0.0, 0.0]
  position_zero_pose: [0.001, 0.0, 0.533]
  axis: [1.0, 0.0, 0.0]
  limits: [-0.261799388, 0.261799388]
  effort: {peak: 1.12}
  velocity: null
  link:
    name: head
    mass: 0.412
    com: [-0.00103952, 1.82267e-05, 0.00517985]
    inertia: {ixx: 0.000552356, iyy: 0.000682132, izz: 0.00073214, ixy: 3.17868e-06, ixz: -7.77318e-06,
      iyz: -4.57784e-07}
- name: l_shoulder_pitch
  index: 16
  parent: waist_pitch
  origin: [-0.035, 0.111, 0.125]
  position_zero_pose: [-0.014, 0.111, 0.43]
  axis: [0.0, 1.0, 0.0]
  limits: [-1.57079633, 2.61799388]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: l_shoulder_pitch_link
    mass: 0.21
    com: [-3.64197e-05, -0.00634825, -0.00664174]
    inertia: {ixx: 8.6676e-05, iyy: 7.29706e-05, izz: 6.69975e-05, ixy: 2.13651e-07, ixz: -8.54331e-08,
      iyz: 3.1487e-06}
- name: l_shoulder_roll
  index: 17
  parent: l_shoulder_pitch
  origin: [0.0, 0.0, 0.0]
  position_zero_pose: [-0.014, 0.111, 0.43]
  axis: [0.0, 0.0, 1.0]
  limits: [0.0, 1.65806279]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: l_shoulder_roll_link
    mass: 0.234
    com: [0.0463619, 0.000747218, -0.00377403]
    inertia: {ixx: 9.55349e-05, iyy: 0.000190701, izz: 0.000167377, ixy: 4.53865e-06, ixz: -1.08196e-05,
      iyz: 4.72738e-07}
- name: l_shoulder_yaw
  index: 18
  parent: l_shoulder_roll
  origin: [0.111, 0.0, 0.0]
  position_zero_pose: [0.097, 0.111, 0.43]
  axis: [1.0, 0.0, 0.0]
  limits: [-1.57079633, 1.57079633]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: l_shoulder_yaw_link
    mass: 0.1965
    com: [-0.00209019, -0.00160227, -0.00270991]
    inertia: {ixx: 6.81049e-05, iyy: 5.30426e-05, izz: 6.51094e-05, ixy: 5.66321e-07, ixz: 1.66316e-06,
      iyz: -1.24947e-07}
- name: l_elbow
  index: 19
  parent: l_shoulder_yaw
  origin: [0.0, 0.0, 0.0]
  position_zero_pose: [0.097, 0.111, 0.43]
  axis: [0.0, 1.0, 0.0]
  limits: [-1.98967535, 0.0]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: l_elbow_link
    mass: 0.216
    com: [0.0664766, 0.000558628999, 0.000962091]
    inertia: {ixx: 0.000103303, iyy: 0.000335228, izz: 0.00035907, ixy: -2.22301e-05, ixz: -7.34962e-07,
      iyz: -7.2663e-07}
- name: l_wrist_yaw
  index: 20
  parent: l_elbow
  origin: [0.0478, 0.0, 0.0]
  position_zero_pose: [0.1448, 0.111, 0.43]
  axis: [1.0, 0.0, 0.0]
  limits: [-1.57079633, 1.57079633]
  effort: {peak: 0.36}
  velocity: null
  link:
    name: l_hand
    mass: 0.0
    com: [0.0, 0.0, 0.0]
    inertia: {ixx: 0.0, iyy: 0.0, izz: 0.0, ixy: 0.0, ixz: 0.0, iyz: 0.0}
- name: l_gripper
  index: 21
  parent: l_wrist_yaw
  origin: [0.0852, 0.0, 0.0]
  position_zero_pose: [0.23, 0.111, 0.43]
  axis: [0.0, 0.0, 1.0]
  limits: [-1.04719755, 1.04719755]
  effort: {peak: 0.36}
  velocity: null
  link:
    name: l_finger
    mass: 0.01
    com: [0.02, 0.0, 0.0]
    inertia: {ixx: 2.175e-07, iyy: 1.20833e-06, izz: 1.05083e-06, ixy: 0.0, ixz: 0.0, iyz: 0.0}
- name: r_shoulder_pitch
  index: 22
  parent: waist_pitch
  origin: [-0.035, -0.111, 0.125]
  position_zero_pose: [-0.014, -0.111, 0.43]
  axis: [0.0, 1.0, 0.0]
  limits: [-1.57079633, 2.61799388]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: r_shoulder_pitch_link
    mass: 0.21
    com: [8.28367e-05, 0.00634824, -0.00666808]
    inertia: {ixx: 8.66688e-05, iyy: 7.29623e-05, izz: 6.69963e-05, ixy: -5.21141e-07, ixz: -6.58521e-08,
      iyz: -3.24962e-06}
- name: r_shoulder_roll
  index: 23
  parent: r_shoulder_pitch
  origin: [0.0, 0.0, 0.0]
  position_zero_pose: [-0.014, -0.111, 0.43]
  axis: [0.0, 0.0, 1.0]
  limits: [-1.65806279, 0.0]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: r_shoulder_roll_link
    mass: 0.234
    com: [0.0463848, -0.00065756, -0.00377395]
    inertia: {ixx: 9.55647e-05, iyy: 0.000190208, izz: 0.000166913, ixy: -4.38002e-06, ixz: -1.0948e-05,
      iyz: -1.91098e-07}
- name: r_shoulder_yaw
  index: 24
  parent: r_shoulder_roll
  origin: [0.111, 0.0, 0.0]
  position_zero_pose: [0.097, -0.111, 0.43]
  axis: [1.0, 0.0, 0.0]
  limits: [-1.57079633, 1.57079633]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: r_shoulder_yaw_link
    mass: 0.1965
    com: [-0.00220452, 0.00160245, -0.00272189]
    inertia: {ixx: 6.80659e-05, iyy: 5.29142e-05, izz: 6.49972e-05, ixy: -6.02001e-07, ixz: 1.21288e-06,
      iyz: 1.21159e-07}
- name: r_elbow
  index: 25
  parent: r_shoulder_yaw
  origin: [0.0, 0.0, 0.0]
  position_zero_pose: [0.097, -0.111, 0.43]
  axis: [0.0, 1.0, 0.0]
  limits: [-1.98967535, 0.0]
  effort: {peak: 3.0}
  velocity: 4.76
  link:
    name: r_elbow_link
    mass: 0.216
    com: [0.0664225, -0.000615512001, 0.00100237]
    inertia: {ixx: 0.000103381, iyy: 0.000336596, izz: 0.000360567, ixy: 2.20497e-05, ixz: -4.53239e-07,
      iyz: 8.95113e-07}
- name: r_wrist_yaw
  index: 26
  parent: r_elbow
  origin: [0.0478, 0.0, 0.0]
  position_zero_pose: [0.1448, -0.111, 0.43]
  axis: [1.0, 0.0, 0.0]
  limits: [-1.57079633, 1.57079633]
  effort: {peak: 0.36}
  velocity: null
  link:
    name: r_hand
    mass: 0.0
    com: [0.0, 0.0, 0.0]
    inertia: {ixx: 0.0, iyy: 0.0, izz: 0.0, ixy: 0.0, ixz: 0.0, iyz: 0.0}
- name: r_gripper
  index: 27
  parent: r_wrist_yaw
  origin: [0.0852, 0.0, 0.0]
  position_zero_pose: [0.23, -0.111, 0.43]
  axis: [0.0, 0.0, 1.0]
  limits: [-1.04719755, 1.04719755]
  effort: {peak: 0.36}
  velocity: null
  link:
    name: r_finger
    mass: 0.01
    com: [0.02, 0.0, 0.0]
    inertia: {ixx: 2.175e-07, iyy: 1.20833e-06, izz: 1.05083e-06, ixy: 0.0, ixz: 0.0, iyz: 0.0}
frames:
- name: l_sole
  link: l_ankle_roll_link
  pos: [0.014, 0.005, -0.04]
- name: l_fsr_ch0_right_front
  link: l_ankle_roll_link
  pos: [0.0555, -0.0185, -0.04]
- name: l_fsr_ch1_left_front
  link: l_ankle_roll_link
  pos: [0.0555, 0.0285, -0.04]
- name: l_fsr_ch2_right_back
  link: l_ankle_roll_link
  pos: [-0.0275, -0.0185, -0.04]
- name: l_fsr_ch3_left_back
  link: l_ankle_roll_link
  pos: [-0.0275, 0.0285, -0.04]
- name: l_sole_corner_front_outer
  link: l_ankle_roll_link
  pos: [0.068, 0.0415, -0.04]
- name: l_sole_corner_front_inner
  link: l_ankle_roll_link
  pos: [0.068, -0.0315, -0.04]
- name: l_sole_corner_back_outer
  link: l_ankle_roll_link
  pos: [-0.04, 0.0415, -0.04]
- name: l_sole_corner_back_inner
  link: l_ankle_roll_link
  pos: [-0.04, -0.0315, -0.04]
- name: l_wrist
  link: l_hand
  pos: [0.0, 0.0, 0.0]
- name: l_hand_urdf
  link: l_hand
  pos: [0.055, 0.0, 0.0]
- name: l_hand_tip
  link: l_hand
  pos: [0.1232, 0.0, 0.0]
- name: r_sole
  link: r_ankle_roll_link
  pos: [0.014, -0.005, -0.04]
- name: r_fsr_ch0_right_front
  link: r_ankle_roll_link
  pos: [0.0555, -0.0285, -0.04]
- name: r_fsr_ch1_left_front
  link: r_ankle_roll_link
  pos: [0.0555, 0.0185, -0.04]
- name: r_fsr_ch2_right_back
  link: r_ankle_roll_link
  pos: [-0.0275, -0.0285, -0.04]
- name: r_fsr_ch3_left_back
  link: r_ankle_roll_link
  pos: [-0.0275, 0.0185, -0.04]
- name: r_sole_corner_front_outer
  link: r_ankle_roll_link
  pos: [0.068, -0.0415, -0.04]
- name: r_sole_corner_front_inner
  link: r_ankle_roll_link
  pos: [0.068, 0.0315, -0.04]
- name: r_sole_corner_back_outer
  link: r_ankle_roll_link
  pos: [-0.04, -0.0415, -0.04]
- name: r_sole_corner_back_inner
  link: r_ankle_roll_link
  pos: [-0.04, 0.0315, -0.04]
- name: r_wrist
  link: r_hand
  pos: [0.0, 0.0, 0.0]
- name: r_hand_urdf
  link: r_hand
  pos: [0.055, 0.0, 0.0]
- name: r_hand_tip
  link: r_hand
  pos: [0.1232, 0.0, 0.0]
- name: head_top
  link: head
  pos: [0.0, 0.0, 0.07]
- name: eyes_center
  link: head
  pos: [0.06, 0.0, -0.004]
- name: l_camera
  link: head
  pos: [0.05, 0.03, -0.004]
- name: r_camera
  link: head
  pos: [0.05, -0.03, -0.004]
- name: imu
  link: torso
  pos: [-0.037, 0.0, 0.07]
- name: imu_mc_hoap3
  link: pelvis
  pos: [-0.0325, 0.0, 0.1095]
contact:
  sole: {length: 0.108, width: 0.073}
  force_sensors:
    frames: [l_fsr_ch0_right_front, l_fsr_ch1_left_front, l_fsr_ch2_right_back, l_fsr_ch3_left_back, r_fsr_ch0_right_front,
      r_fsr_ch1_left_front, r_fsr_ch2_right_back, r_fsr_ch3_left_back]
postures:
  zero:
    com_from_root: [-0.0217745, 0.000346446, 0.0124291]
    com_from_sole_midpoint: [-0.000774453, 0.000346446, 0.317429]
  stance:
    q: {l_hip_yaw: 0.174532925199, l_hip_roll: 0.0872664625997, l_hip_pitch: -0.174532925199, l_knee: 0.349065850399,
      l_ankle_pitch: -0.174532925199, l_ankle_roll: -0.10471975512, r_hip_yaw: -0.174532925199, r_hip_roll: -0.0872664625997,
      r_hip_pitch: -0.174532925199, r_knee: 0.349065850399, r_ankle_pitch: -0.174532925199, r_ankle_roll: 0.10471975512,
      waist_pitch: 0.0, neck_yaw: 0.0, neck_pitch: 0.0, neck_roll: 0.0, l_shoulder_pitch: 0.872664625997,
      l_shoulder_roll: 0.523598775598, l_shoulder_yaw: 0.523598775598, l_elbow: -1.0471975512, l_wrist_yaw: -0.523598775598,
      l_gripper: 0.0, r_shoulder_pitch: 0.872664625997, r_shoulder_roll: -0.523598775598, r_shoulder_yaw: -0.523598775598,
      r_elbow: -1.0471975512, r_wrist_yaw: 0.523598775598, r_gripper: 0.0}
    com_from_root: [-0.0266398, 0.000349445, 0.00496274]
    com_from_sole_midpoint: [-0.00155024, 0.000349445, 0.306067]
    l_sole_from_root: [-0.0250895, 0.0634177, -0.301104]
    r_sole_from_root: [-0.0250895, -0.0634177, -0.301104]
verification: {stance_com_height_with_fingers: 0.3061664}

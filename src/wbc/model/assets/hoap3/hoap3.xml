<!--
  HOAP-3 (Fujitsu miniature humanoid) for wbc: the one description of the robot.
  Pinocchio loads it (pinocchio.buildModelFromMJCF) for the controller's kinematics and MuJoCo
  loads it (through scene.xml) for the simulation, so the two cannot drift apart.

  Written by the wbc authors from the HOAP-3 facts (the manual's link lengths, joint ranges,
  torques, mass-property sheet and sole/sensor figure). Conventions:
  - SI units: m, kg, kg m^2, rad, N m.
  - Every body frame is parallel to the pelvis frame at q = 0 (x forward, y left, z up), so every
    body pos is a plain offset and every joint axis is +x, +y or +z; a positive angle turns the
    child by the right-hand rule. Inertias are about the body CoM, in those axes.
  - Joint order (q index 0..27) is the order of the joints in this file:
    l_hip_yaw l_hip_roll l_hip_pitch l_knee l_ankle_pitch l_ankle_roll, the same six for r_,
    waist_pitch, neck_yaw neck_pitch neck_roll, l_shoulder_pitch l_shoulder_roll l_shoulder_yaw
    l_elbow l_wrist_yaw l_gripper, the same six for r_.
  - At q = 0 the legs are straight, the soles flat and both arms point straight forward.
  - Sites: l_sole / r_sole at the sole-rectangle centres (108 x 73 mm soles), four force-sensor
    sites per sole (l_fsr_ch0..3, r_fsr_ch0..3) in the sole plane, hands, head, cameras, imu.
  - Contact: each sole touches the floor through four small pads (l_pad_ch*, r_pad_ch*), one
    under each force sensor, the way HOAP-3's soles rest on their load cells.
  - The massless links of the facts (neck pitch, hands) carry a 1e-6 kg placeholder, because
    MuJoCo refuses massless moving bodies; the grippers carry the facts' assumed 10 g finger.
  - Servo model (simulation only, Pinocchio ignores it): position actuators kp = 50 N m/rad
    with a velocity gain kv = 1.7 N m s/rad inside the torque limit (the manual's peak torque),
    passive joint damping 0.3 N m s/rad, armature 0.005 kg m^2; the RC-servo joints (neck,
    wrists, grippers) get kp = 5, kv = 0.17 and damping 0.03, sized to their 10x smaller
    torques. See docs/model.md for why.
-->
<mujoco model="hoap3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <default>
    <joint damping="0.3" armature="0.005"/>
    <position kp="50" kv="1.7"/>
    <default class="rc_servo">
      <joint damping="0.03" armature="0.0005"/>
      <position kp="5" kv="0.17"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" size="0.012" rgba="0.75 0.75 0.8 1" density="0"/>
    </default>
    <default class="pad">
      <geom type="sphere" size="0.004" contype="1" conaffinity="0" condim="3" friction="0.8 0.005 0.0001"
            group="3" rgba="0.9 0.3 0.2 1" density="0"/>
    </default>
    <site size="0.003" rgba="0.2 0.6 0.9 1" group="4"/>
  </default>

  <worldbody>
    <body name="pelvis" pos="0 0 0.305">
      <freejoint name="root"/>
      <inertial pos="-0.0322707 0.000329172 0.0111375" mass="0.417" fullinertia="0.000660777 0.000170178 0.000642117 -4.93444e-06 6.74647e-06 1.51777e-06"/>
      <geom class="visual" type="box" pos="-0.03 0 -0.03" size="0.035 0.06 0.03"/>
      <body name="l_hip_yaw_link" pos="-0.035 0.039 -0.055">
        <inertial pos="0.00225088 0.00300449 0.0335846" mass="0.0587" fullinertia="4.32083e-05 5.98222e-05 2.95769e-05 3.85905e-07 2.91155e-06 -5.71594e-06"/>
        <joint name="l_hip_yaw" axis="0 0 1" range="-0.523598776 1.57079633" actuatorfrcrange="-3 3"/>
        <body name="l_hip_roll_link" pos="0 0 0">
          <inertial pos="0.00238665 0.00124723 -0.00271179" mass="0.21" fullinertia="5.45564e-05 5.85697e-05 6.93238e-05 6.18331e-07 4.43105e-07 -5.11967e-07"/>
          <joint name="l_hip_roll" axis="1 0 0" range="-0.34906585 0.523598776" actuatorfrcrange="-4.5 4.5"/>
          <body name="l_hip_pitch_link" pos="0 0 0">
            <inertial pos="0.00627642 0.003315019999 -0.0699224" mass="0.519" fullinertia="0.000714361 0.000669044 0.000333124 2.11288e-05 -1.04299e-05 -2.93471e-05"/>
            <joint name="l_hip_pitch" axis="0 1 0" range="-1.41371669 1.22173048" actuatorfrcrange="-3 3"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.105"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.105" size="0.02"/>
            <body name="l_knee_link" pos="0 0 -0.105">
              <inertial pos="0.00537031 0.004877729999 -0.0508386" mass="0.328" fullinertia="0.000331772 0.000273517 0.000210989 8.60718e-06 -2.62826e-05 1.58357e-05"/>
              <joint name="l_knee" axis="0 1 0" range="0 2.25147474" actuatorfrcrange="-4.5 4.5"/>
              <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.105"/>
              <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.105" size="0.018"/>
              <body name="l_ankle_pitch_link" pos="0 0 -0.105">
                <inertial pos="0.00369219 0.00119731 0.00292057" mass="0.195" fullinertia="5.3146e-05 5.26905e-05 6.35542e-05 8.92463e-07 2.67585e-07 8.6738e-07"/>
                <joint name="l_ankle_pitch" axis="0 1 0" range="-1.04719755 1.04719755" actuatorfrcrange="-4.5 4.5"/>
                <body name="l_ankle_roll_link" pos="0 0 0">
                  <inertial pos="0.00827642 0.0033462 -0.0292236" mass="0.154" fullinertia="8.19287e-05 0.00017831 0.000219156 -2.84694e-06 1.63411e-05 2.72205e-06"/>
                  <joint name="l_ankle_roll" axis="1 0 0" range="-0.41887902 0.41887902" actuatorfrcrange="-3 3"/>
                  <geom class="visual" type="box" pos="0.014 0.005 -0.0345" size="0.054 0.0365 0.0035"/>
                  <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.031"/>
                  <geom class="pad" name="l_pad_ch0_right_front" pos="0.0555 -0.0185 -0.036"/>
                  <geom class="pad" name="l_pad_ch1_left_front" pos="0.0555 0.0285 -0.036"/>
                  <geom class="pad" name="l_pad_ch2_right_back" pos="-0.0275 -0.0185 -0.036"/>
                  <geom class="pad" name="l_pad_ch3_left_back" pos="-0.0275 0.0285 -0.036"/>
                  <site name="l_sole" pos="0.014 0.005 -0.04"/>
                  <site name="l_fsr_ch0_right_front" pos="0.0555 -0.0185 -0.04"/>
                  <site name="l_fsr_ch1_left_front" pos="0.0555 0.0285 -0.04"/>
                  <site name="l_fsr_ch2_right_back" pos="-0.0275 -0.0185 -0.04"/>
                  <site name="l_fsr_ch3_left_back" pos="-0.0275 0.0285 -0.04"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_hip_yaw_link" pos="-0.035 -0.039 -0.055">
        <inertial pos="0.0022399 -0.003015 0.0335846" mass="0.0587" fullinertia="4.32046e-05 5.98251e-05 2.95761e-05 -4.07692e-07 2.93763e-06 5.70458e-06"/>
        <joint name="r_hip_yaw" axis="0 0 1" range="-1.57079633 0.523598776" actuatorfrcrange="-3 3"/>
        <body name="r_hip_roll_link" pos="0 0 0">
          <inertial pos="0.0023778 -0.00113482 -0.00272697" mass="0.21" fullinertia="5.47365e-05 5.87096e-05 6.94143e-05 -5.13879e-07 4.50011e-07 8.93597e-07"/>
          <joint name="r_hip_roll" axis="1 0 0" range="-0.523598776 0.34906585" actuatorfrcrange="-4.5 4.5"/>
          <body name="r_hip_pitch_link" pos="0 0 0">
            <inertial pos="0.00616508 -0.003263920001 -0.0698208" mass="0.519" fullinertia="0.000715435 0.000669659 0.000333437 -1.85334e-05 -1.0466e-05 2.86176e-05"/>
            <joint name="r_hip_pitch" axis="0 1 0" range="-1.41371669 1.22173048" actuatorfrcrange="-3 3"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.105"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.105" size="0.02"/>
            <body name="r_knee_link" pos="0 0 -0.105">
              <inertial pos="0.00536785 -0.004697500001 -0.0508521" mass="0.328" fullinertia="0.000334738 0.000273483 0.000214004 -9.48167e-06 -2.63054e-05 -1.52711e-05"/>
              <joint name="r_knee" axis="0 1 0" range="0 2.25147474" actuatorfrcrange="-4.5 4.5"/>
              <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.105"/>
              <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.105" size="0.018"/>
              <body name="r_ankle_pitch_link" pos="0 0 -0.105">
                <inertial pos="0.00366853 -0.00133746 0.00293669" mass="0.195" fullinertia="5.2975e-05 5.27906e-05 6.35459e-05 -9.54911e-07 2.9698e-07 -5.8574e-07"/>
                <joint name="r_ankle_pitch" axis="0 1 0" range="-1.04719755 1.04719755" actuatorfrcrange="-4.5 4.5"/>
                <body name="r_ankle_roll_link" pos="0 0 0">
                  <inertial pos="0.00827642 -0.00324167 -0.0292236" mass="0.154" fullinertia="8.20349e-05 0.00017831 0.000219262 3.47988e-06 1.63411e-05 -3.30179e-06"/>
                  <joint name="r_ankle_roll" axis="1 0 0" range="-0.41887902 0.41887902" actuatorfrcrange="-3 3"/>
                  <geom class="visual" type="box" pos="0.014 -0.005 -0.0345" size="0.054 0.0365 0.0035"/>
                  <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.031"/>
                  <geom class="pad" name="r_pad_ch0_right_front" pos="0.0555 -0.0285 -0.036"/>
                  <geom class="pad" name="r_pad_ch1_left_front" pos="0.0555 0.0185 -0.036"/>
                  <geom class="pad" name="r_pad_ch2_right_back" pos="-0.0275 -0.0285 -0.036"/>
                  <geom class="pad" name="r_pad_ch3_left_back" pos="-0.0275 0.0185 -0.036"/>
                  <site name="r_sole" pos="0.014 -0.005 -0.04"/>
                  <site name="r_fsr_ch0_right_front" pos="0.0555 -0.0285 -0.04"/>
                  <site name="r_fsr_ch1_left_front" pos="0.0555 0.0185 -0.04"/>
                  <site name="r_fsr_ch2_right_back" pos="-0.0275 -0.0285 -0.04"/>
                  <site name="r_fsr_ch3_left_back" pos="-0.0275 0.0185 -0.04"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="torso" pos="0 0 0">
        <inertial pos="-0.049489 0.000892912 0.0841741" mass="3.26" fullinertia="0.0121947 0.0175644 0.0156708 0.000295479 0.000684001 0.000145795"/>
        <joint name="waist_pitch" axis="0 1 0" range="0 1.55334303" actuatorfrcrange="-4.5 4.5"/>
        <geom class="visual" type="capsule" fromto="0 0 0 -0.035 0 0.125"/>
        <geom class="visual" type="capsule" fromto="0 0 0 -0.035 0.111 0.125"/>
        <geom class="visual" type="capsule" fromto="0 0 0 -0.035 -0.111 0.125"/>
        <geom class="visual" type="box" pos="-0.045 0 0.07" size="0.05 0.085 0.07"/>
        <site name="imu" pos="-0.037 0 0.07"/>
        <body name="neck_yaw_link" pos="-0.035 0 0.125">
          <inertial pos="0.00539731 -0.00158067 0.0564034" mass="0.071" fullinertia="6.90569e-05 6.41244e-05 3.33541e-05 1.08546e-06 -9.83691e-06 5.08942e-06"/>
          <joint name="neck_yaw" class="rc_servo" axis="0 0 1" range="-1.04719755 1.04719755" actuatorfrcrange="-1.12 1.12"/>
          <geom class="visual" type="capsule" fromto="0 0 0 0.015 0 0.103"/>
          <body name="neck_pitch_link" pos="0.015 0 0.103">
            <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-10 1e-10 1e-10"/>
            <joint name="neck_pitch" class="rc_servo" axis="0 1 0" range="-0.261799388 0.785398163" actuatorfrcrange="-1.12 1.12"/>
            <body name="head" pos="0 0 0">
              <inertial pos="-0.00103952 1.82267e-05 0.00517985" mass="0.412" fullinertia="0.000552356 0.000682132 0.00073214 3.17868e-06 -7.77318e-06 -4.57784e-07"/>
              <joint name="neck_roll" class="rc_servo" axis="1 0 0" range="-0.261799388 0.261799388" actuatorfrcrange="-1.12 1.12"/>
              <geom class="visual" type="sphere" pos="0 0 0.02" size="0.045"/>
              <site name="head_top" pos="0 0 0.07"/>
              <site name="eyes_center" pos="0.06 0 -0.004"/>
              <site name="l_camera" pos="0.05 0.03 -0.004"/>
              <site name="r_camera" pos="0.05 -0.03 -0.004"/>
            </body>
          </body>
        </body>
        <body name="l_shoulder_pitch_link" pos="-0.035 0.111 0.125">
          <inertial pos="-3.64197e-05 -0.00634825 -0.00664174" mass="0.21" fullinertia="8.6676e-05 7.29706e-05 6.69975e-05 2.13651e-07 -8.54331e-08 3.1487e-06"/>
          <joint name="l_shoulder_pitch" axis="0 1 0" range="-1.57079633 2.61799388" actuatorfrcrange="-3 3"/>
          <body name="l_shoulder_roll_link" pos="0 0 0">
            <inertial pos="0.0463619 0.000747218 -0.00377403" mass="0.234" fullinertia="9.55349e-05 0.000190701 0.000167377 4.53865e-06 -1.08196e-05 4.72738e-07"/>
            <joint name="l_shoulder_roll" axis="0 0 1" range="0 1.65806279" actuatorfrcrange="-3 3"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0.111 0 0"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0.111 0 0" size="0.017"/>
            <body name="l_shoulder_yaw_link" pos="0.111 0 0">
              <inertial pos="-0.00209019 -0.00160227 -0.00270991" mass="0.1965" fullinertia="6.81049e-05 5.30426e-05 6.51094e-05 5.66321e-07 1.66316e-06 -1.24947e-07"/>
              <joint name="l_shoulder_yaw" axis="1 0 0" range="-1.57079633 1.57079633" actuatorfrcrange="-3 3"/>
              <body name="l_elbow_link" pos="0 0 0">
                <inertial pos="0.0664766 0.000558628999 0.000962091" mass="0.216" fullinertia="0.000103303 0.000335228 0.00035907 -2.22301e-05 -7.34962e-07 -7.2663e-07"/>
                <joint name="l_elbow" axis="0 1 0" range="-1.98967535 0" actuatorfrcrange="-3 3"/>
                <geom class="visual" type="capsule" fromto="0 0 0 0.0478 0 0"/>
                <geom class="visual" type="capsule" fromto="0 0 0 0.16 0 0" size="0.015"/>
                <body name="l_hand" pos="0.0478 0 0">
                  <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-10 1e-10 1e-10"/>
                  <joint name="l_wrist_yaw" class="rc_servo" axis="1 0 0" range="-1.57079633 1.57079633" actuatorfrcrange="-0.36 0.36"/>
                  <geom class="visual" type="capsule" fromto="0 0 0 0.0852 0 0"/>
                  <site name="l_wrist" pos="0 0 0"/>
                  <site name="l_hand_urdf" pos="0.055 0 0"/>
                  <site name="l_hand_tip" pos="0.1232 0 0"/>
                  <body name="l_finger" pos="0.0852 0 0">
                    <inertial pos="0.02 0 0" mass="0.01" fullinertia="2.175e-07 1.20833e-06 1.05083e-06 0 0 0"/>
                    <joint name="l_gripper" class="rc_servo" axis="0 0 1" range="-1.04719755 1.04719755" actuatorfrcrange="-0.36 0.36"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
        <body name="r_shoulder_pitch_link" pos="-0.035 -0.111 0.125">
          <inertial pos="8.28367e-05 0.00634824 -0.00666808" mass="0.21" fullinertia="8.66688e-05 7.29623e-05 6.69963e-05 -5.21141e-07 -6.58521e-08 -3.24962e-06"/>
          <joint name="r_shoulder_pitch" axis="0 1 0" range="-1.57079633 2.61799388" actuatorfrcrange="-3 3"/>
          <body name="r_shoulder_roll_link" pos="0 0 0">
            <inertial pos="0.0463848 -0.00065756 -0.00377395" mass="0.234" fullinertia="9.55647e-05 0.000190208 0.000166913 -4.38002e-06 -1.0948e-05 -1.91098e-07"/>
            <joint name="r_shoulder_roll" axis="0 0 1" range="-1.65806279 0" actuatorfrcrange="-3 3"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0.111 0 0"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0.111 0 0" size="0.017"/>
            <body name="r_shoulder_yaw_link" pos="0.111 0 0">
              <inertial pos="-0.00220452 0.00160245 -0.00272189" mass="0.1965" fullinertia="6.80659e-05 5.29142e-05 6.49972e-05 -6.02001e-07 1.21288e-06 1.21159e-07"/>
              <joint name="r_shoulder_yaw" axis="1 0 0" range="-1.57079633 1.57079633" actuatorfrcrange="-3 3"/>
              <body name="r_elbow_link" pos="0 0 0">
                <inertial pos="0.0664225 -0.000615512001 0.00100237" mass="0.216" fullinertia="0.000103381 0.000336596 0.000360567 2.20497e-05 -4.53239e-07 8.95113e-07"/>
                <joint name="r_elbow" axis="0 1 0" range="-1.98967535 0" actuatorfrcrange="-3 3"/>
                <geom class="visual" type="capsule" fromto="0 0 0 0.0478 0 0"/>
                <geom class="visual" type="capsule" fromto="0 0 0 0.16 0 0" size="0.015"/>
                <body name="r_hand" pos="0.0478 0 0">
                  <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-10 1e-10 1e-10"/>
                  <joint name="r_wrist_yaw" class="rc_servo" axis="1 0 0" range="-1.57079633 1.57079633" actuatorfrcrange="-0.36 0.36"/>
                  <geom class="visual" type="capsule" fromto="0 0 0 0.0852 0 0"/>
                  <site name="r_wrist" pos="0 0 0"/>
                  <site name="r_hand_urdf" pos="0.055 0 0"/>
                  <site name="r_hand_tip" pos="0.1232 0 0"/>
                  <body name="r_finger" pos="0.0852 0 0">
                    <inertial pos="0.02 0 0" mass="0.01" fullinertia="2.175e-07 1.20833e-06 1.05083e-06 0 0 0"/>
                    <joint name="r_gripper" class="rc_servo" axis="0 0 1" range="-1.04719755 1.04719755" actuatorfrcrange="-0.36 0.36"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <keyframe>
    <!-- stance: knees bent 20 deg, toes out 10 deg, arms 50 deg down and abducted 30 deg, elbows bent
         60 deg (the facts' rest posture) with ankle roll = -hip roll so that both soles are flat;
         the pelvis is placed so that the soles rest on the floor, centred on the world origin. -->
    <key name="stance" qpos="0.02521088 0 0.30102266 1 0 0 0 0.174532925199 0.0872664625997 -0.174532925199 0.349065850399 -0.174532925199 -0.0872664625997 -0.174532925199 -0.0872664625997 -0.174532925199 0.349065850399 -0.174532925199 0.0872664625997 0 0 0 0 0.872664625997 0.523598775598 0.523598775598 -1.0471975512 -0.523598775598 0 0.872664625997 -0.523598775598 -0.523598775598 -1.0471975512 0.523598775598 0"/>
    <!-- walk: the walking stance: feet parallel under the hips (sole centres 8.8 cm apart, 1.5 cm
         between the soles), knees bent 40 deg with hip and ankle pitch -20 deg (soles flat, trunk
         upright, the CoM 7 mm lower than at the stance): the legs can carry the CoM over either
         sole centre and lift the other foot, and a knee alone carries the weight at ~60 % of its
         4.5 N m (docs/walking.md). -->
    <key name="walk" qpos="0.021 0 0.292335455305 1 0 0 0 0 0 -0.349065850399 0.698131700798 -0.349065850399 0 0 0 -0.349065850399 0.698131700798 -0.349065850399 0 0 0 0 0 0.872664625997 0.523598775598 0.523598775598 -1.0471975512 -0.523598775598 0 0.872664625997 -0.523598775598 -0.523598775598 -1.0471975512 0.523598775598 0"/>
  </keyframe>

  <actuator>
    <position name="l_hip_yaw" joint="l_hip_yaw" inheritrange="1"/>
    <position name="l_hip_roll" joint="l_hip_roll" inheritrange="1"/>
    <position name="l_hip_pitch" joint="l_hip_pitch" inheritrange="1"/>
    <position name="l_knee" joint="l_knee" inheritrange="1"/>
    <position name="l_ankle_pitch" joint="l_ankle_pitch" inheritrange="1"/>
    <position name="l_ankle_roll" joint="l_ankle_roll" inheritrange="1"/>
    <position name="r_hip_yaw" joint="r_hip_yaw" inheritrange="1"/>
    <position name="r_hip_roll" joint="r_hip_roll" inheritrange="1"/>
    <position name="r_hip_pitch" joint="r_hip_pitch" inheritrange="1"/>
    <position name="r_knee" joint="r_knee" inheritrange="1"/>
    <position name="r_ankle_pitch" joint="r_ankle_pitch" inheritrange="1"/>
    <position name="r_ankle_roll" joint="r_ankle_roll" inheritrange="1"/>
    <position name="waist_pitch" joint="waist_pitch" inheritrange="1"/>
    <position name="neck_yaw" class="rc_servo" joint="neck_yaw" inheritrange="1"/>
    <position name="neck_pitch" class="rc_servo" joint="neck_pitch" inheritrange="1"/>
    <position name="neck_roll" class="rc_servo" joint="neck_roll" inheritrange="1"/>
    <position name="l_shoulder_pitch" joint="l_shoulder_pitch" inheritrange="1"/>
    <position name="l_shoulder_roll" joint="l_shoulder_roll" inheritrange="1"/>
    <position name="l_shoulder_yaw" joint="l_shoulder_yaw" inheritrange="1"/>
    <position name="l_elbow" joint="l_elbow" inheritrange="1"/>
    <position name="l_wrist_yaw" class="rc_servo" joint="l_wrist_yaw" inheritrange="1"/>
    <position name="l_gripper" class="rc_servo" joint="l_gripper" inheritrange="1"/>
    <position name="r_shoulder_pitch" joint="r_shoulder_pitch" inheritrange="1"/>
    <position name="r_shoulder_roll" joint="r_shoulder_roll" inheritrange="1"/>
    <position name="r_shoulder_yaw" joint="r_shoulder_yaw" inheritrange="1"/>
    <position name="r_elbow" joint="r_elbow" inheritrange="1"/>
    <position name="r_wrist_yaw" class="rc_servo" joint="r_wrist_yaw" inheritrange="1"/>
    <position name="r_gripper" class="rc_servo" joint="r_gripper" inheritrange="1"/>
  </actuator>

  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
  </sensor>
</mujoco>

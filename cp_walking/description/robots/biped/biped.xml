<!--
  Biped in the spirit of the DLR Biped: about 50 kg, two 6-DoF legs, thigh and shank 0.40 m.
  Single source for MuJoCo and for pinocchio (pinocchio.buildModelFromMJCF).

  Frames: world z up, x forward, y left. Pelvis origin = midpoint between the hip joint centres.
  Joint axes and signs (right-hand rule about the axis, identical for both legs):
    *_hip_yaw     axis +z  positive = toes turn left
    *_hip_roll    axis +x  positive = foot moves to +y (left)
    *_hip_pitch   axis +y  positive = leg swings backward (hip flexion is negative)
    *_knee        axis +y  positive = flexion (range [0, 2.4]: no hyperextension)
    *_ankle_pitch axis +y  positive = toes down
    *_ankle_roll  axis +x  positive = the sole's +y (left) edge goes up
  The three hip axes intersect at the hip centre, the two ankle axes at the ankle centre.
  Below the ankle roll link sits the 6-axis F/T sensor (site *_foot_ft_site, origin of the light
  sole body *_sole); *_sole_site is the centre of the sole's bottom face (the kinematic foot frame).
  Inertias are given explicitly (inertial elements) so MuJoCo and pinocchio use identical values;
  geoms only serve collision and display.
  Actuators: stiff position servos kp=1e5 Nm/rad, kv=1000 Nm s/rad (velocity lag kv/kp = 10 ms),
  |tau| <= 400 Nm, ctrlrange = joint range; joint armature 0.2 kg m^2, damping 2 Nm s/rad.
  kv: with kv=300 the whole robot rocks on the stance ankle at about 9 Hz with a damping ratio
  of 0.08, and the CP loop drives that mode (measured: lateral ZMP std 7.6 mm standing on one
  foot under the CP law, T_ech = 0.1 s); kv=1000 damps it (0.4 mm).
  Contact: solref="0.002 2" (stiff, over-damped sole/floor contact), solimp="0.9 0.99 0.001"
  (MuJoCo's default impedance at contact, 0.9). The default-like solref "0.01 1" lets the foot
  rock on the floor at about 2 Hz, lightly damped (ZMP std 0.78 mm vs 0.02 mm standing on one
  foot with constant commands). The impedance 0.95 used before 2026-12-18 made the constraint at
  the sole box's corners twice as hard (softness (1 - d) / d = 0.053 instead of 0.111): the
  load then leapt between the corners: on the CoM-bobbing plan the measured CoP jumped by more
  than 3 cm within one tick 48 to 81 times per second of single support (19 to 28 with 0.9) and
  a loaded sole was on an edge in 23 to 60 % of the ticks (8 to 9 %), and the extended and LIP
  laws fell on 7 and 9 of 10 sensor seeds (test/perf/fall_trace.py; resource/docs/results.md, "the sole contact").
  The sole stays stiff, about half as stiff as before (sim_bridge/sole_contact.py: 4.7 um of
  penetration under the robot's weight and 2.6e5 N m/rad in roll, against 2.1 um and 5.8e5).
  Collision: floor contype=1 conaffinity=1; robot geoms contype=0 conaffinity=1, so every robot
  geom touches the floor but no two robot geoms collide with each other.
-->
<mujoco model="cp_biped">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>

  <!-- the CoM height of the standing posture and of walking without a height profile [m]
       (cp_walking.core.model.robot_model.RobotModel.nominal_com_height) -->
  <custom>
    <numeric name="nominal_com_height" data="0.85"/>
  </custom>

  <default>
    <joint type="hinge" armature="0.2" damping="2.0"/>
    <position kp="100000" kv="1000" forcerange="-400 400"/>
    <geom contype="0" conaffinity="1" condim="3" friction="1.0 0.005 0.0001"
          solref="0.002 2" solimp="0.9 0.99 0.001" rgba="0.7 0.7 0.75 1"/>
    <default class="sole">
      <geom type="box" size="0.10 0.05 0.01" rgba="0.2 0.2 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="1"
          rgba="0.8 0.85 0.8 1"/>

    <body name="pelvis" pos="0 0 0.9">
      <freejoint name="root"/>
      <inertial pos="0 0 0.03" mass="8.0" diaginertia="0.08 0.05 0.09"/>
      <geom name="pelvis_geom" type="box" size="0.08 0.15 0.06" pos="0 0 0.03"/>
      <site name="imu_site" pos="0 0 0.05" size="0.01"/>
      <body name="torso" pos="0 0 0.10">
        <inertial pos="0 0 0.25" mass="20.4" diaginertia="0.60 0.50 0.30"/>
        <geom name="torso_geom" type="box" size="0.10 0.15 0.22" pos="0 0 0.25"/>
      </body>

      <body name="left_hip_yaw_link" pos="0 0.10 0">
        <inertial pos="0 0 0.04" mass="0.6" diaginertia="0.001 0.001 0.001"/>
        <joint name="left_hip_yaw" axis="0 0 1" range="-0.6 0.6"/>
        <body name="left_hip_roll_link">
          <inertial pos="0 0 0" mass="0.6" diaginertia="0.001 0.001 0.001"/>
          <joint name="left_hip_roll" axis="1 0 0" range="-0.5 0.5"/>
          <body name="left_thigh">
            <inertial pos="0 0 -0.17" mass="5.0" diaginertia="0.075 0.075 0.01"/>
            <joint name="left_hip_pitch" axis="0 1 0" range="-2.0 0.8"/>
            <geom name="left_thigh_geom" type="capsule" fromto="0 0 -0.05 0 0 -0.35" size="0.06"/>
            <body name="left_shank" pos="0 0 -0.40">
              <inertial pos="0 0 -0.16" mass="3.0" diaginertia="0.045 0.045 0.005"/>
              <joint name="left_knee" axis="0 1 0" range="0 2.4"/>
              <geom name="left_shank_geom" type="capsule" fromto="0 0 -0.05 0 0 -0.34"
                    size="0.05"/>
              <body name="left_ankle_pitch_link" pos="0 0 -0.40">
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.0005 0.0005 0.0005"/>
                <joint name="left_ankle_pitch" axis="0 1 0" range="-1.0 0.8"/>
                <body name="left_ankle">
                  <inertial pos="0.01 0 -0.03" mass="1.2" diaginertia="0.003 0.004 0.004"/>
                  <joint name="left_ankle_roll" axis="1 0 0" range="-0.5 0.5"/>
                  <geom name="left_ankle_geom" type="box" size="0.05 0.035 0.02"
                        pos="0 0 -0.03"/>
                  <body name="left_sole" pos="0 0 -0.06">
                    <inertial pos="0 0 -0.03" mass="0.1" diaginertia="0.0001 0.0003 0.00035"/>
                    <site name="left_foot_ft_site" pos="0 0 0" size="0.01"/>
                    <geom name="left_sole_geom" class="sole" pos="0 0 -0.03"/>
                    <site name="left_sole_site" pos="0 0 -0.04" size="0.01"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="right_hip_yaw_link" pos="0 -0.10 0">
        <inertial pos="0 0 0.04" mass="0.6" diaginertia="0.001 0.001 0.001"/>
        <joint name="right_hip_yaw" axis="0 0 1" range="-0.6 0.6"/>
        <body name="right_hip_roll_link">
          <inertial pos="0 0 0" mass="0.6" diaginertia="0.001 0.001 0.001"/>
          <joint name="right_hip_roll" axis="1 0 0" range="-0.5 0.5"/>
          <body name="right_thigh">
            <inertial pos="0 0 -0.17" mass="5.0" diaginertia="0.075 0.075 0.01"/>
            <joint name="right_hip_pitch" axis="0 1 0" range="-2.0 0.8"/>
            <geom name="right_thigh_geom" type="capsule" fromto="0 0 -0.05 0 0 -0.35"
                  size="0.06"/>
            <body name="right_shank" pos="0 0 -0.40">
              <inertial pos="0 0 -0.16" mass="3.0" diaginertia="0.045 0.045 0.005"/>
              <joint name="right_knee" axis="0 1 0" range="0 2.4"/>
              <geom name="right_shank_geom" type="capsule" fromto="0 0 -0.05 0 0 -0.34"
                    size="0.05"/>
              <body name="right_ankle_pitch_link" pos="0 0 -0.40">
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.0005 0.0005 0.0005"/>
                <joint name="right_ankle_pitch" axis="0 1 0" range="-1.0 0.8"/>
                <body name="right_ankle">
                  <inertial pos="0.01 0 -0.03" mass="1.2" diaginertia="0.003 0.004 0.004"/>
                  <joint name="right_ankle_roll" axis="1 0 0" range="-0.5 0.5"/>
                  <geom name="right_ankle_geom" type="box" size="0.05 0.035 0.02"
                        pos="0 0 -0.03"/>
                  <body name="right_sole" pos="0 0 -0.06">
                    <inertial pos="0 0 -0.03" mass="0.1" diaginertia="0.0001 0.0003 0.00035"/>
                    <site name="right_foot_ft_site" pos="0 0 0" size="0.01"/>
                    <geom name="right_sole_geom" class="sole" pos="0 0 -0.03"/>
                    <site name="right_sole_site" pos="0 0 -0.04" size="0.01"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="left_hip_yaw" joint="left_hip_yaw" ctrlrange="-0.6 0.6"/>
    <position name="left_hip_roll" joint="left_hip_roll" ctrlrange="-0.5 0.5"/>
    <position name="left_hip_pitch" joint="left_hip_pitch" ctrlrange="-2.0 0.8"/>
    <position name="left_knee" joint="left_knee" ctrlrange="0 2.4"/>
    <position name="left_ankle_pitch" joint="left_ankle_pitch" ctrlrange="-1.0 0.8"/>
    <position name="left_ankle_roll" joint="left_ankle_roll" ctrlrange="-0.5 0.5"/>
    <position name="right_hip_yaw" joint="right_hip_yaw" ctrlrange="-0.6 0.6"/>
    <position name="right_hip_roll" joint="right_hip_roll" ctrlrange="-0.5 0.5"/>
    <position name="right_hip_pitch" joint="right_hip_pitch" ctrlrange="-2.0 0.8"/>
    <position name="right_knee" joint="right_knee" ctrlrange="0 2.4"/>
    <position name="right_ankle_pitch" joint="right_ankle_pitch" ctrlrange="-1.0 0.8"/>
    <position name="right_ankle_roll" joint="right_ankle_roll" ctrlrange="-0.5 0.5"/>
  </actuator>

  <sensor>
    <jointpos name="left_hip_yaw_pos" joint="left_hip_yaw"/>
    <jointpos name="left_hip_roll_pos" joint="left_hip_roll"/>
    <jointpos name="left_hip_pitch_pos" joint="left_hip_pitch"/>
    <jointpos name="left_knee_pos" joint="left_knee"/>
    <jointpos name="left_ankle_pitch_pos" joint="left_ankle_pitch"/>
    <jointpos name="left_ankle_roll_pos" joint="left_ankle_roll"/>
    <jointpos name="right_hip_yaw_pos" joint="right_hip_yaw"/>
    <jointpos name="right_hip_roll_pos" joint="right_hip_roll"/>
    <jointpos name="right_hip_pitch_pos" joint="right_hip_pitch"/>
    <jointpos name="right_knee_pos" joint="right_knee"/>
    <jointpos name="right_ankle_pitch_pos" joint="right_ankle_pitch"/>
    <jointpos name="right_ankle_roll_pos" joint="right_ankle_roll"/>
    <jointvel name="left_hip_yaw_vel" joint="left_hip_yaw"/>
    <jointvel name="left_hip_roll_vel" joint="left_hip_roll"/>
    <jointvel name="left_hip_pitch_vel" joint="left_hip_pitch"/>
    <jointvel name="left_knee_vel" joint="left_knee"/>
    <jointvel name="left_ankle_pitch_vel" joint="left_ankle_pitch"/>
    <jointvel name="left_ankle_roll_vel" joint="left_ankle_roll"/>
    <jointvel name="right_hip_yaw_vel" joint="right_hip_yaw"/>
    <jointvel name="right_hip_roll_vel" joint="right_hip_roll"/>
    <jointvel name="right_hip_pitch_vel" joint="right_hip_pitch"/>
    <jointvel name="right_knee_vel" joint="right_knee"/>
    <jointvel name="right_ankle_pitch_vel" joint="right_ankle_pitch"/>
    <jointvel name="right_ankle_roll_vel" joint="right_ankle_roll"/>
    <framequat name="imu_quat" objtype="site" objname="imu_site"/>
    <gyro name="imu_gyro" site="imu_site"/>
    <accelerometer name="imu_acc" site="imu_site"/>
    <force name="left_foot_ft_force" site="left_foot_ft_site"/>
    <torque name="left_foot_ft_torque" site="left_foot_ft_site"/>
    <force name="right_foot_ft_force" site="right_foot_ft_site"/>
    <torque name="right_foot_ft_torque" site="right_foot_ft_site"/>
  </sensor>
</mujoco>

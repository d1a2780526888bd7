# TALOS (PAL Robotics): 90.27 kg, two 6-DoF legs (thigh 0.38 m, shank 0.325 m, ankle to sole
# 0.107 m), 0.21 x 0.13 m soles; torso, arms and head locked. Its MJCF is made on the user's
# machine by build_mjcf.py from talos_reduced_box.urdf of the installed Python package
# example-robot-data and cached in ~/.cache/cp_walking/robots/talos/<key>/talos.xml (the URDF is
# CC BY-NC-ND 3.0 by its header: this repository ships neither it nor the MJCF; README.md here).
# Format: cp_walking/description/robot.py. Units: m, rad. The names are build_mjcf.py's
# (test/test_talos_model.py checks that they agree).
robot:
  model_builder: build_mjcf.py
  # the URDF's joints: hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll
  joints: [leg_left_1_joint, leg_left_2_joint, leg_left_3_joint, leg_left_4_joint,
           leg_left_5_joint, leg_left_6_joint, leg_right_1_joint, leg_right_2_joint,
           leg_right_3_joint, leg_right_4_joint, leg_right_5_joint, leg_right_6_joint]
  # the URDF's root link; its body frame sits at the midpoint of the hip centres (README.md)
  base_body: base_link
  # the heaviest upper-body link (17.6 kg): the model error's CoM offset moves its CoM
  torso_body: torso_2_link
  imu: {site: imu_site, quat: imu_quat, gyro: imu_gyro, accelerometer: imu_acc}
  # the sole body's origin is the ankle F/T sensor (leg_*_6_link's origin); the sole site is the
  # URDF's (and the SRDF's end effector) {side}_sole_link frame
  feet:
    left: {sole_body: leg_left_sole, sole_geom: leg_left_sole_geom, ft_site: leg_left_ft_site,
           sole_site: left_sole_link, force: leg_left_ft_force, torque: leg_left_ft_torque}
    right: {sole_body: leg_right_sole, sole_geom: leg_right_sole_geom,
            ft_site: leg_right_ft_site, sole_site: right_sole_link, force: leg_right_ft_force,
            torque: leg_right_ft_torque}
  encoders: {position: "{joint}_pos", velocity: "{joint}_vel"}
  # footsteps.ReachLimits, measured with ClosedFormIK on the built model (README.md: the table
  # with the reasons); the sole size is the model's
  reach: {max_dx: 0.40, min_lateral: 0.15, max_lateral: 0.36, max_dyaw: 0.6,
          min_com_dz: -0.15, max_com_dz: 0.01, max_com_accel: 3.0}
  # none: with the config file's values the biped's controller walks TALOS (README.md)
  parameters: {}

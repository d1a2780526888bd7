# The package's biped: about 50 kg, two 6-DoF legs, thigh and shank 0.40 m, 0.20 x 0.10 m
# soles (biped.xml's header has its frames, axes, sensors and servos).
# Format: cp_walking/description/robot.py. Units: m, rad.
robot:
  model: biped.xml
  joints: [left_hip_yaw, left_hip_roll, left_hip_pitch, left_knee, left_ankle_pitch,
           left_ankle_roll, right_hip_yaw, right_hip_roll, right_hip_pitch, right_knee,
           right_ankle_pitch, right_ankle_roll]
  base_body: pelvis
  torso_body: torso
  imu: {site: imu_site, quat: imu_quat, gyro: imu_gyro, accelerometer: imu_acc}
  feet:
    left: {sole_body: left_sole, sole_geom: left_sole_geom, ft_site: left_foot_ft_site,
           sole_site: left_sole_site, force: left_foot_ft_force, torque: left_foot_ft_torque}
    right: {sole_body: right_sole, sole_geom: right_sole_geom, ft_site: right_foot_ft_site,
            sole_site: right_sole_site, force: right_foot_ft_force,
            torque: right_foot_ft_torque}
  encoders: {position: "{joint}_pos", velocity: "{joint}_vel"}
  # footsteps.ReachLimits (the defaults there are this robot's, measured as its docstring says)
  reach: {max_dx: 0.45, min_lateral: 0.12, max_lateral: 0.40, max_dyaw: 0.6,
          min_com_dz: -0.10, max_com_dz: 0.02, max_com_accel: 3.0, max_step_height: 0.15,
          max_incline: 0.30}
  # the config file's values are this robot's: no per-robot parameters
  parameters: {}

# Parameters of every cp_walking node (ros__parameters form, loaded with --params-file).
# `cp-walking simulate` reads the same sections, so the in-process loop and the ROS graph run
# the same numbers. Doubles are written with a decimal point (rclpy rejects 1000 for a double).
# The robot's mass, g and nominal CoM height come from the model (cp_walking/description/biped.xml).
# Sections are keyed /**/NODE, which rcl matches in any namespace (a plain NODE key matches only
# /NODE, so a robot started with __ns:=/NS would not get its parameters). There is no "/**"
# section on purpose: with one, rcl lets a node's file section win over `-p name:=value`.

"/**/footstep_planner":
  ros__parameters:
    plan_file: ""                 # empty: config/paper_plan.yaml of the installed package
    publish_period: 1.0           # [s] re-publication period of the (latched) plan

"/**/state_estimator":
  ros__parameters:
    contact_on_threshold: 50.0    # [N]
    contact_off_threshold: 25.0   # [N]
    com_velocity_cutoff: 60.0     # [Hz]
    multibody_cutoff: 10.0        # [Hz] low-pass of the z-double-dot and L-dot estimates
    compensate_sole_weight: true
    tilt_correction_time: 0.3     # [s] IMU roll/pitch corrected from the flat stance foot
    ft_rezero: true               # re-zero each F/T sensor while its foot is in the air
    dt: 0.001                     # [s]
    control_rate: 1000.0          # [Hz] estimation and control: 500.0 / 250.0 run every 2nd / 4th
                                  # tick; the same in sim_bridge, which extrapolates in between

"/**/cp_controller":
  ros__parameters:
    controller: extended          # lip (5) | extended (17)-(18): the only difference of a comparison
    walk_start_time: 0.5          # [s] sim time at which the plan starts (= zmp_admittance_controller's)
    min_double_support: 0.05      # [s] both feet support at least this long around each step
                                  # switch (the plan's double_support may be 0, the paper's)
    t_ech: 0.07                   # [s] end of the control horizon of (5)/(18)
    support_margin: 0.015         # [m] projection polygon = soles shrunk by this margin
    preview_steps: 3
    step_adjustment: true         # move the next footstep when the ZMP cannot capture the CP (no
                                  # undisturbed walk of the suite changes: resource/docs/pushes.md)
    step_adjustment_threshold: 0.01  # [m] smallest footprint move made (bounds the revisions)
    step_adjustment_window: 0.85  # latest swing phase s at which the footprint may move
    step_adjustment_com_drop: 0.05  # [m] a recovery step this long lowers the CoM this much, once
    step_adjustment_lower_reach: 0.40  # [m] (|dx| from the stance foot): resource/docs/pushes.md
    # Fall detection from the sensors (resource/docs/design.md, "Falls"): the first that holds puts the gait in FALLEN
    fall_cp_distance: 0.3         # [m] CP this far outside the hull of both soles
    fall_tilt: 0.52               # [rad] pelvis tilt by the IMU (30 deg)
    fall_com_drop: 0.1            # [m] estimated CoM this far below the planned height
    fall_no_contact_time: 0.1     # [s] no foot in contact (F/T) for this long

"/**/zmp_admittance_controller":
  ros__parameters:
    zmp_model: measured           # measured (the paper's (22): F_z and z measured) | lip
    k_f: 0.5                      # [1/kg] force gain of (21)-(22)
    feedforward_gain: 0.0         # 0: the paper's pure (22); 1: with the model feedforward
    zmp_filter_time: 0.02         # [s] first-order filter on the projected ZMP
    accel_limit: 5.0              # [m/s^2] bound on the commanded CoM acceleration
    touchdown_depth: 0.02         # [m] max ground search below the expected ground
    touchdown_speed: 0.05         # [m/s] ground search speed after the planned landing time
    swing_height: 0.05            # [m]
    walk_start_time: 0.5          # [s] (= cp_controller's)
    min_double_support: 0.05      # [s] (= cp_controller's)
    dt: 0.001                     # [s]
    ik_solver: closed_form        # closed_form | dls
    ik_max_iterations: 4
    ik_tolerance: 0.000001        # [m, rad]
    # After a detected fall (gait FALLEN): move to a crouch in joint space (resource/docs/design.md, "Falls")
    fall_crouch_dz: -0.2          # [m] CoM height of the crouch below the nominal 0.85 m
    fall_joint_speed: 2.0         # [rad/s] peak joint speed of the move into the crouch

"/**/sim_bridge":
  ros__parameters:
    mode: lockstep                # lockstep | realtime
    rate: 1000.0                  # [Hz] physics rate (= 1 / MJCF timestep)
    control_rate: 1000.0          # [Hz] as state_estimator's (checked)
    sensor_rate: 0.0              # [Hz] sensor topics and ground truth; 0 = control_rate
    command_timeout: 0.5          # [s] wall time to wait for a command in lockstep
    fall_height: 0.45             # [m] pelvis height below which the robot has fallen
    # Sensors (sim_bridge/sensor_model.py); ideal_sensors: true publishes exact readings.
    ideal_sensors: false
    sensor_seed: 1
    encoder_bits: 19              # absolute joint encoders, 2 pi / 2^19 rad (e.g. RLS AksIM-2 19 bit)
    imu_tilt_accuracy: 0.0035     # [rad] roll/pitch error, 0.2 deg (Xsens MTi-300: 0.2 deg static)
    imu_noise_density: 0.000175   # [rad/s/sqrt(Hz)] gyro noise, 0.01 deg/s/sqrt(Hz) (MTi-300)
    imu_bias_stability: 0.000048  # [rad/s] gyro bias, 10 deg/h (MTi-300 in-run bias stability)
    imu_accel_noise_density: 0.00059  # [m/s^2/sqrt(Hz)] 60 ug/sqrt(Hz) (MTi-300)
    ft_force_noise: 0.3           # [N] per sample (ATI Mini85 resolution about 1/4 N)
    ft_torque_noise: 0.015        # [N m] per sample (ATI Mini85 resolution about 1/80 N m)
    ft_force_offset: 2.0          # [N] zero drift left after taring (0.1 % of a 1900 N range)
    ft_torque_offset: 0.1         # [N m] zero drift left after taring (0.1 % of an 80 N m range)
    # Compliant plant (sim_bridge/plant.py, resource/docs/results.md, "Compliant plant"), built into the simulated
    # model only; 0 = rigid, as the controller's model. `cp-walking simulate --plant compliant`:
    # ankle_stiffness 352.1, ankle_damping 8.8 (HRP-2's ankle flexibility scaled to 50 kg)
    ankle_stiffness: 0.0          # [N m/rad] series spring ankle -> sole, pitch and roll
    ankle_damping: 0.0            # [N m s/rad] its damping
    servo_bandwidth: 0.0          # [Hz] first-order lag of every joint servo's reference; 0 = none

# Parameters of every cp_walking node (ros__parameters form, loaded with --params-file).
# `cp-walking simulate` reads the same sections, so the in-process loop and the ROS graph run
# the same numbers. Doubles are written with a decimal point (rclpy rejects 1000 for a double).
footstep_planner:
  ros__parameters:
    plan_file: ""                 # empty: config/paper_plan.yaml of the installed package
    publish_period: 1.0           # [s] re-publication period of the (latched) plan

state_estimator:
  ros__parameters:
    contact_on_threshold: 50.0    # [N]
    contact_off_threshold: 25.0   # [N]
    com_velocity_cutoff: 60.0     # [Hz]
    multibody_cutoff: 10.0        # [Hz] low-pass of the z-double-dot and L-dot estimates
    compensate_sole_weight: true
    dt: 0.001                     # [s]

cp_controller:
  ros__parameters:
    controller: extended          # lip | extended
    t_ech: 0.15                   # [s] (0.1 tracks the paper plan closer, but only 0.15 walks the 30 cm plan)
    com_height: 0.85              # [m]
    walk_start_time: 0.5          # [s] sim time at which the plan starts
    support_margin: 0.015         # [m] projection polygon = soles shrunk by this margin
    preview_steps: 3

zmp_admittance_controller:
  ros__parameters:
    controller: extended          # lip | extended (model of the feedforward)
    k_f: 0.005                    # [1/kg]
    feedforward_gain: 1.0
    zmp_filter_time: 0.03         # [s] first-order filter on the projected ZMP
    accel_limit: 15.0             # [m/s^2]
    com_height: 0.85              # [m]
    touchdown_depth: 0.02         # [m] max ground search below the expected ground
    touchdown_speed: 0.05         # [m/s] ground search speed after the planned landing time
    swing_height: 0.05            # [m]
    walk_start_time: 0.5          # [s]
    dt: 0.001                     # [s]
    ik_solver: closed_form        # closed_form | dls
    ik_max_iterations: 4
    ik_tolerance: 0.000001        # [m, rad]

sim_bridge:
  ros__parameters:
    mode: lockstep                # lockstep | realtime
    rate: 1000.0                  # [Hz] physics rate (= 1 / MJCF timestep)
    command_timeout: 0.5          # [s] wall time to wait for a command in lockstep
    fall_height: 0.45             # [m] pelvis height below which the robot has fallen

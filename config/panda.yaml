# The Franka Emika Panda's 7 arm joints (config/robots/panda_arm.urdf, from example-robot-data, Apache-2.0).
# A reachable sinusoid about a pose inside the joint limits, the paper's gains per joint, and
# the paper's step fault on the first two actuators (alpha = [0.5, 0.7] at 4 s). Values the
# paper does not give are ours (docs/arms.md). Per-joint lists have one value per joint of the
# URDF, in its order; robot_description (a path relative to this file, or URDF text) set on
# arm_plant applies to ftc_controller and fault_detector too.
/**/arm_plant:
  ros__parameters:
    robot_description: robots/panda_arm.urdf
    dt: 0.001
    initial_positions: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]     # = q_d(0)
    initial_velocities: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]    # = qdot_d(0)
    sync: lockstep
    real_time_factor: 0.0
    torque_limit: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    disturbance_amplitude: [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05]
    disturbance_frequency: [3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0]
    disturbance_phase: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    disturbance_noise_std: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    disturbance_seed: 0
    command_timeout: 0.05
    clock_period: 0.01
    wait_for_readers: [ftc_controller, bag_recorder]
    wait_for_clock_readers: [fault_injector, bag_recorder]
    wait_for_fault_injector: 1

/**/trajectory_generator:
  ros__parameters:
    amplitude: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]
    frequency: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    phase: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    offset: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
    duration: 10.0

/**/ftc_controller:
  ros__parameters:
    controller: ftc
    lambda: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
    ks: [8.0, 8.0, 8.0, 8.0, 8.0, 8.0, 8.0]
    gamma: [50.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0]
    alpha_bounds: [0.1, 1.0]
    alpha_initial: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    model_mass_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    wait_for_readers: [bag_recorder]
    wait_for_fault_injector: 1       # nor before the fault schedule has arrived
    pid_kp: [40.0, 40.0, 40.0, 40.0, 40.0, 40.0, 40.0]
    pid_ki: [100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]
    pid_kd: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]
    mrac_gamma: [300.0, 300.0, 300.0, 300.0, 300.0, 300.0, 300.0]
    mrac_theta_max: 10.0
    mrac_model_frequency: 2.0
    smc_lambda: [40.0, 40.0, 40.0, 40.0, 40.0, 40.0, 40.0]
    smc_k1: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]
    smc_k2: [20.0, 20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
    smc_power: 0.3
    smc_boundary: 0.002
    integral_gain: [1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0]

/**/fault_injector:
  ros__parameters:
    profile: step
    alpha_fault: [0.5, 0.7, 1.0, 1.0, 1.0, 1.0, 1.0]
    fault_time: 4.0

# The fault detector (docs/detection.md) on this arm, against the nominal URDF model
# (learning_time 0). Learning fits the URDF's base parameters (pinocchio's joint torque
# regressor: 15 for the 3-DoF arm, 43 for the Panda); over 2 s of this motion that fit drifts
# on weakly excited joints (Panda joint 7: a residual of 0.26 N m against commands below
# 0.05 N m), so it is off here (docs/arms.md). The floor is twice the unmodelled disturbance's
# amplitude (0.05 N m on every joint), which the small wrist joints see at its full size.
/**/fault_detector:
  ros__parameters:
    alpha_threshold: 0.85
    residual_floor: 0.1              # N m
    hold_time: 0.03                  # s
    learning_time: 0.0               # s: the nominal URDF model (see above)
    filter_bandwidth: 50.0           # rad/s

/**/bag_recorder:
  ros__parameters:
    output: bag
    storage: mcap
    topics: []
    wait_for_fault_injector: 1       # read states and clock once the schedule is in the bag

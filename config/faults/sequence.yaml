# The paper scenario with a fault that changes: alpha [0.8, 0.9] at 4 s, [0.5, 0.7] at 5.5 s, [0.3, 0.6] at 7 s (sequence profile; docs/faults.md).
# Written by `python -m tools.fault_configs` from config/paper.yaml: edit that, or the tool.
# Values the paper does not give are ours; docs/calibration.md says why each was chosen.
# Sections are "/**/<node>": rcl applies them in any namespace (one file for every arm).
/**/arm_plant:
  ros__parameters:
    link_masses: [1.0, 0.8]          # Table 1, kg
    link_lengths: [0.5, 0.4]         # Table 1, m
    gravity: 9.81
    coriolis: consistent
    dt: 0.001
    initial_positions: [0.0, 0.0]    # = q_d(0)
    initial_velocities: [0.5, 0.5]   # = qdot_d(0), which ftc's gamma = 50 needs: from rest (qdot(0) = 0)
                                     # ftc stops at t = 0.004 s, the command past max_command (README,
                                     # "Results on the paper scenario"); from rest gamma <= 9 runs
    sync: lockstep
    real_time_factor: 0.0
    torque_limit: [0.0, 0.0]         # no saturation in the paper scenario
    disturbance_amplitude: [0.05, 0.03]
    disturbance_frequency: [3.0, 5.0]
    disturbance_phase: [0.0, 0.0]
    disturbance_noise_std: [0.0, 0.0]
    disturbance_seed: 0
    command_timeout: 0.05
    clock_period: 0.01               # /clock at 100 Hz; step data carry their own stamps
    # Start gate: the first step waits until these read joint_states / the clock and the
    # fault schedule has arrived, so nodes started by hand in any order record step 0.
    # Without a recorder: wait_for_readers: [ftc_controller], wait_for_clock_readers: [fault_injector].
    wait_for_readers: [ftc_controller, bag_recorder]
    wait_for_clock_readers: [fault_injector, bag_recorder]
    wait_for_fault_injector: 1

/**/trajectory_generator:
  ros__parameters:
    amplitude: [0.5, 0.5]
    frequency: [1.0, 1.0]
    phase: [0.0, 0.0]
    offset: [0.0, 0.0]
    duration: 10.0

/**/ftc_controller:
  ros__parameters:
    controller: ftc
    lambda: [5.0, 5.0]
    ks: [8.0, 8.0]
    gamma: [50.0, 50.0]              # needs the start at qdot_d(0) (arm_plant initial_velocities)
    alpha_bounds: [0.1, 1.0]
    alpha_initial: [1.0, 1.0]
    link_masses: [1.0, 0.8]
    link_lengths: [0.5, 0.4]
    gravity: 9.81
    coriolis: consistent
    wait_for_readers: [bag_recorder]  # the first answer waits for the recorder ([] without one)
    wait_for_fault_injector: 1       # nor before the fault schedule has arrived
    # Comparison methods of Table 3 (docs/comparison_methods.md; tools/tune_comparison.py):
    # the same feedback budget as ftc (stiffness <= Ks Lambda, damping <= Ks + Lambda M_ii),
    # free parameters from a grid search for the lowest post-fault RMSE(q).
    pid_kp: [40.0, 40.0]
    pid_ki: [429.2, 3849.8]          # 0.5 of each joint's Routh limit Kp Kd / M_ii
    pid_kd: [10.43, 8.213]
    mrac_gamma: [300.0, 300.0]
    mrac_theta_max: 10.0             # 1 / alpha_bounds[0]
    mrac_model_frequency: 2.0
    smc_lambda: [40.0, 40.0]
    smc_k1: [0.0, 23.44]
    smc_k2: [20.0, 20.0]
    smc_power: 0.3
    smc_boundary: 0.002
    # ftc_rls, beyond the paper (docs/estimator.md): a least-squares alpha_hat with covariance
    # resetting, and an integral disturbance estimate; same lambda, ks and gamma as ftc.
    rls_bandwidth: 300.0
    rls_weight: 1.0
    rls_forgetting_time: 2.0
    rls_bias_variance: 1.0
    rls_reset_ratio: 0.05
    rls_reset_floor: 0.05
    rls_reset_steps: 2
    integral_gain: [10000.0, 1000.0]

/**/fault_injector:
  ros__parameters:
    profile: sequence
    alpha_fault: [0.5, 0.7]          # not used by a sequence
    fault_time: 4.0                  # the first event may not be before it; metrics start here
    events: [4.0, 0.8, 0.9, 5.5, 0.5, 0.7, 7.0, 0.3, 0.6]   # [t, alpha1, alpha2, ...]

# Beyond the paper: fault detection and isolation (docs/detection.md). It learns the healthy
# arm over learning_time, then flags an actuator that delivers less than alpha_threshold of
# its command for hold_time. Its model is the controller's nominal one.
/**/fault_detector:
  ros__parameters:
    alpha_threshold: 0.85
    residual_floor: 0.05             # N m
    hold_time: 0.03                  # s
    learning_time: 2.0               # s
    filter_bandwidth: 50.0           # rad/s
    link_masses: [1.0, 0.8]
    link_lengths: [0.5, 0.4]
    gravity: 9.81
    coriolis: consistent

/**/bag_recorder:
  ros__parameters:
    output: bag
    storage: mcap
    topics: []
    wait_for_fault_injector: 1       # read states and clock once the schedule is in the bag

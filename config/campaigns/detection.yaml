# How well does fault_detector find and isolate each fault profile? Each profile at 4 s on the
# paper scenario, with a plant whose masses and lengths are up to +-20 % off the nominal model
# the controller and the detector use, and sensor noise; seeded samples per profile.
#   ftc_arm sweep config/campaigns/detection.yaml --out runs/detection
# Profile values that one profile uses are ignored by the others: the sequence's events, the
# bias, and which joint sticks (joint 2).
base: ../paper.yaml
controllers: [ftc, ftc_rls]
grid:
  fault_injector.profile: [step, ramp, intermittent, sequence, bias, stuck]
  fault_injector.events: [[4.0, 0.8, 0.9, 5.5, 0.5, 0.7, 7.0, 0.3, 0.6]]
  fault_injector.bias: [[0.5, -0.3]]
  fault_injector.stuck_joints: [[0, 1]]
  arm_plant.torque_limit: [[60.0, 30.0]]   # a stuck joint's integral must not run away (docs/estimator.md)
  ftc_controller.torque_limit: [[60.0, 30.0]]
random:
  samples: 20
  seed: 2027
  arm_plant.link_masses: {uniform: [[0.8, 0.64], [1.2, 0.96]]}    # Table 1 +-20 %
  arm_plant.link_lengths: {uniform: [[0.4, 0.32], [0.6, 0.48]]}   # Table 1 +-20 %
  arm_plant.position_noise_std: {uniform: [[0.0, 0.0], [2.0e-4, 2.0e-4]]}
  arm_plant.velocity_noise_std: {uniform: [[0.0, 0.0], [2.0e-3, 2.0e-3]]}
  arm_plant.noise_seed: {integers: [0, 1000000]}

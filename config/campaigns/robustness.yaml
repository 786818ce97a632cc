# Where do the laws stop working? Fault time x magnitude on a grid; for each cell, seeded
# samples of the fault profile, a model error of up to +-20 % (the plant's masses and lengths
# against the controller's nominal Table 1 values) and sensor noise.
#   ftc_arm sweep config/campaigns/robustness.yaml --out runs/robustness
base: ../paper.yaml
controllers: [ftc, ctc, pid_fc, mrac_pid, ftsmc_fc, ftc_rls]
grid:
  fault_injector.fault_time: [2.0, 3.0, 4.0, 5.0, 6.0]
  fault_injector.alpha_fault: [[0.3, 0.3], [0.4, 0.5], [0.5, 0.7], [0.7, 0.8], [0.9, 0.9]]
random:
  samples: 20
  seed: 2026
  fault_injector.profile: {choice: [step, ramp, intermittent]}   # ramp over 1 s; 0.5 s of every 1 s
  arm_plant.link_masses: {uniform: [[0.8, 0.64], [1.2, 0.96]]}    # Table 1 +-20 %
  arm_plant.link_lengths: {uniform: [[0.4, 0.32], [0.6, 0.48]]}   # Table 1 +-20 %
  arm_plant.position_noise_std: {uniform: [[0.0, 0.0], [2.0e-4, 2.0e-4]]}
  arm_plant.velocity_noise_std: {uniform: [[0.0, 0.0], [2.0e-3, 2.0e-3]]}
  arm_plant.noise_seed: {integers: [0, 1000000]}

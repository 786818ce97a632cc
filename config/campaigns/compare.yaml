# Every law side by side on the same arms (docs/comparison.md): the paper's fault (alpha = [0.5, 0.7]
# at 4 s, a step), 200 seeded samples of a model error of up to +-20 % (the plant's masses and
# lengths against the controller's nominal Table 1 values) and of sensor noise, each drawn once
# and run by every law; one applied-torque limit for all of them.
#   ftc_arm compare config/campaigns/compare.yaml --out runs/compare
base: ../paper.yaml
controllers: [ftc, ctc, ftc_rls, ctc_i, ftc_i, pid_fc, mrac_pid, ftsmc_fc]
grid:
  # one value each: a setting every run shares (the base file has no limit)
  arm_plant.torque_limit: [[60.0, 30.0]]        # N m, what the actuators can give
  ftc_controller.torque_limit: [[60.0, 30.0]]   # the laws that clip their command clip to the same
random:
  samples: 200
  seed: 2027
  arm_plant.link_masses: {uniform: [[0.8, 0.64], [1.2, 0.96]]}    # Table 1 +-20 %
  arm_plant.link_lengths: {uniform: [[0.4, 0.32], [0.6, 0.48]]}   # Table 1 +-20 %
  arm_plant.position_noise_std: {uniform: [[0.0, 0.0], [2.0e-4, 2.0e-4]]}
  arm_plant.velocity_noise_std: {uniform: [[0.0, 0.0], [2.0e-3, 2.0e-3]]}
  arm_plant.noise_seed: {integers: [0, 1000000]}
compare:
  reference: ftc        # the paper's law: the others are paired against it, its feedback is the budget
  confidence: 0.95
  tolerance: 0.1        # a law's stiffness, damping or integral may exceed ftc's by 10 % before it is flagged
  bootstrap: 2000
  seed: 0

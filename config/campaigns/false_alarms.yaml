# Does fault_detector stay quiet on a healthy arm? 100 seeded fault-free runs of the paper
# scenario with sensor noise on and the plant's masses and lengths up to +-20 % off the nominal
# model; any detection is a false alarm.
#   ftc_arm sweep config/campaigns/false_alarms.yaml --out runs/false_alarms
base: ../paper.yaml
controllers: [ftc, ftc_rls, ctc]
grid:
  fault_injector.fault_time: [-1.0]
random:
  samples: 100
  seed: 2028
  arm_plant.link_masses: {uniform: [[0.8, 0.64], [1.2, 0.96]]}    # Table 1 +-20 %
  arm_plant.link_lengths: {uniform: [[0.4, 0.32], [0.6, 0.48]]}   # Table 1 +-20 %
  arm_plant.position_noise_std: {uniform: [[5.0e-5, 5.0e-5], [2.0e-4, 2.0e-4]]}
  arm_plant.velocity_noise_std: {uniform: [[5.0e-4, 5.0e-4], [2.0e-3, 2.0e-3]]}
  arm_plant.noise_seed: {integers: [0, 1000000]}

# The 7-DoF Panda (config/panda.yaml) on the batch engine: a loss of half the effectiveness on
# each actuator in turn, at 4 s, with the controller's model off by up to 10 % per link and
# seeded sensor noise; 7 x 143 = 1,001 runs of ftc (docs/arms.md, docs/benchmarks.md).
#   ftc_arm sweep config/campaigns/panda.yaml --out runs/panda
base: ../panda.yaml
controllers: [ftc]
grid:
  fault_injector.alpha_fault: [
    [0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
    [1.0, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0],
    [1.0, 1.0, 0.5, 1.0, 1.0, 1.0, 1.0],
    [1.0, 1.0, 1.0, 0.5, 1.0, 1.0, 1.0],
    [1.0, 1.0, 1.0, 1.0, 0.5, 1.0, 1.0],
    [1.0, 1.0, 1.0, 1.0, 1.0, 0.5, 1.0],
    [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.5]]
  arm_plant.position_noise_std: [[0.0002, 0.0002, 0.0002, 0.0002, 0.0002, 0.0002, 0.0002]]
  arm_plant.velocity_noise_std: [[0.002, 0.002, 0.002, 0.002, 0.002, 0.002, 0.002]]
random:
  samples: 143
  seed: 22
  ftc_controller.model_mass_scale: {uniform: [[0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9], [1.1, 1.1, 1.1, 1.1, 1.1, 1.1, 1.1]]}
  arm_plant.noise_seed: {integers: [0, 1000000]}

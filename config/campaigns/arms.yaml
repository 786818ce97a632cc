# The shipped URDF arms on the batch engine: the paper's step fault on actuators 1 and 2, each
# law over a grid of fault depths, with the controller's model 10 % heavy on every link.
#   ftc_arm sweep config/campaigns/arms.yaml --out runs/arms
base: ../three_dof.yaml
controllers: [ftc, ctc, ftc_rls]
grid:
  fault_injector.alpha_fault: [[0.3, 0.5, 1.0], [0.5, 0.7, 1.0], [0.7, 0.9, 1.0], [1.0, 1.0, 1.0]]
  ftc_controller.model_mass_scale: [[1.0, 1.0, 1.0], [1.1, 1.1, 1.1]]

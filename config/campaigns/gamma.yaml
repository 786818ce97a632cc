# The adaptation gain's trade-off on the paper scenario: how gamma moves alpha_hat's settling
# and error against the tracking error. The paper's Table 2 settling (0.084 / 0.238 s) is
# reproduced near gamma = 10; the shipped gamma = 50 settles in 0.026 / 0.025 s.
#   ftc_arm sweep config/campaigns/gamma.yaml --out runs/gamma
base: ../paper.yaml
controllers: [ftc]
grid:
  ftc_controller.gamma: [[2.0, 2.0], [3.0, 3.0], [5.0, 5.0], [7.0, 7.0], [10.0, 10.0], [15.0, 15.0],
                         [20.0, 20.0], [30.0, 30.0], [50.0, 50.0], [70.0, 70.0], [100.0, 100.0]]

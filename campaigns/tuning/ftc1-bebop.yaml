# FTC 1 parameters (k_a+, k_a-, J_th, W = diag(w1, w2)) on the stochastic GE fault scenario
# bebop-hover (Table 5.5 settings): minimise the mean height RMSE over 12 training seeds, judge
# on 40 held-out seeds. Parameters are optimised in logistic coordinates inside their bounds;
# the central-difference step (0.2 in those coordinates) smooths the seed-averaged cost.
# gcs tune campaigns/tuning/ftc1-bebop.yaml --workers 2 --json ftc1-bebop.json
name: ftc1-bebop
problem: scenario
runs:
  - {method: cg, gradient: central}
fd_step: 0.2
max_iter: 8
gtol: 1.0e-6
ftol: 1.0e-4
scenario:
  scenario: bebop-hover
  controller: ftc1
  baseline: pd
  params:
    - {path: controllers.ftc1.params.ka_pos, initial: 0.5, lower: 0.0, upper: 1.0}
    - {path: controllers.ftc1.params.ka_neg, initial: 0.2, lower: 0.0, upper: 1.0}
    - {path: detector_params.j_th, initial: 0.2, lower: 0.01, upper: 2.0}
    - {path: detector_params.w.0, initial: 1.0, lower: 0.01, upper: 20.0}
    - {path: detector_params.w.1, initial: 0.5, lower: 0.01, upper: 20.0}
  train_seeds: {start: 0, count: 12}
  test_seeds: {start: 100, count: 40}

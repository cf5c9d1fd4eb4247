# Thesis Table 4.3: PD gains of the reduced model (4.1), Table 4.2 parameters, cost (4.16).
# x0 = (0, 0, pi/4, pi/4, pi/4, 0, 0, 0), references (1, 0, 0, pi/6), R = 1e-5, gains 1.5,
# 0-5 s, RK4 step 0.01 s (the section's defaults).
# gcs tune campaigns/tuning/table-4-3.yaml --workers 2 --json table-4-3.json
name: table-4-3
problem: reduced_pd
runs:
  - {method: cg, gradient: forward}    # thesis: approximated gradient, J = 0.8450
  - {method: cg, gradient: adjoint}    # thesis: analytic gradient, J = 0.7904
  - {method: bfgs, gradient: forward}  # scipy quasi-Newton, for comparison
  - {method: lbfgsb, gradient: forward}
fd_step: 1.0e-6
max_iter: 300
gtol: 1.0e-5

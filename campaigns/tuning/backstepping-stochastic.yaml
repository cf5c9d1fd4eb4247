# Thesis 4.2.7: backstepping gains (Kp, Kv, K_eta, K_omega) of the full model (4.20), cost
# (4.30), with a stochastic reference (second order, xi = 1/sqrt2, wn = 0.2 rad/s,
# sigma_RN^2 = 3) and torque disturbances (first order, a0 = 1 rad/s, sigma_RN^2 = 0.1),
# h = 0.02 s, 10 s.
# gcs tune campaigns/tuning/backstepping-stochastic.yaml --workers 2
name: backstepping-stochastic
problem: full_backstepping
runs:
  - {method: cg, gradient: forward}
fd_step: 1.0e-6
max_iter: 30
gtol: 1.0e-5
ftol: 1.0e-6
full:
  signal_seed: 0
  reference_signal:
    - {order: 2, cutoff_rad_s: 0.2, variance: 3.0}
    - {order: 2, cutoff_rad_s: 0.2, variance: 3.0}
    - {order: 2, cutoff_rad_s: 0.2, variance: 3.0}
  torque_disturbance:
    - {order: 1, cutoff_rad_s: 1.0, variance: 0.1}
    - {order: 1, cutoff_rad_s: 1.0, variance: 0.1}
    - {order: 1, cutoff_rad_s: 1.0, variance: 0.1}

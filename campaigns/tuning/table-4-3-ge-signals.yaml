# Thesis 4.3.1: the reduced-model PD tuned with stochastic GE-like disturbances: delta_z on
# z_ref (second order, xi = 1/sqrt2, wn = 5.5 rad/s, variance 5) and delta_p, delta_q,
# delta_r on the body rates (first order, 1 rad/s, variances 5, 5, 1).
name: table-4-3-ge-signals
problem: reduced_pd
runs:
  - {method: cg, gradient: adjoint}
  - {method: cg, gradient: forward}
max_iter: 200
reduced:
  compare_table_4_3: false
  signal_seed: 1
  z_ref_signal: {order: 2, cutoff_rad_s: 5.5, variance: 5.0}
  rate_disturbance:
    - {order: 1, cutoff_rad_s: 1.0, variance: 5.0}
    - {order: 1, cutoff_rad_s: 1.0, variance: 5.0}
    - {order: 1, cutoff_rad_s: 1.0, variance: 1.0}

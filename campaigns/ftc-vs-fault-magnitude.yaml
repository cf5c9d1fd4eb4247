# PD / FTC 1 / FTC 2 on hover-ge with stochastic GE altimeter faults of growing size.
# gcs campaign campaigns/ftc-vs-fault-magnitude.yaml --workers 2
name: ftc-vs-fault-magnitude
scenarios: [hover-ge]
controllers: [pd, ftc1, ftc2]
seeds: {start: 0, count: 20}
set:
  fault: stochastic_ge
  truth_threshold_m: 0.05
grid:
  fault_params.magnitude_m: [0.1, 0.2, 0.3, 0.4]

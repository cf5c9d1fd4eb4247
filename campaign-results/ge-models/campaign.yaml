name: ge-models
scenarios:
- hover-ge
controllers:
- pd
- ftc1
seeds:
  start: 0
  count: 10
set:
  fault: stochastic_ge
  truth_threshold_m: 0.05
grid:
  ground_effect:
  - thesis
  - cheeseman_bennett
  - none
  fault_params.magnitude_m:
  - 0.15
  - 0.3
executor: local
workers: null
address: null
out: null

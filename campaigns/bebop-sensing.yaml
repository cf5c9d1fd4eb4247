# The Bebop 2 set-up (Table 5.5 settings): camera rate and vision latency vs the strategies.
# gcs campaign campaigns/bebop-sensing.yaml --executor ray
name: bebop-sensing
scenarios: [bebop-hover]
controllers: [pd, ftc1, ftc2, ftc1_kf]
seeds: {start: 0, count: 10}
grid:
  vision_period_s: [0.05, 0.0667, 0.1]
  vision_delay_s: [0.0, 0.05, 0.1]

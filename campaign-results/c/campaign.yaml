name: c
scenarios:
- hover-ge
controllers:
- pd
seeds:
  start: 0
  count: 1
set: {}
grid: {}
executor: local
workers: null
address: null
out: null

# Random frame loss on the bus: 0 to 50 % of the frames lost, per gait and hosting (the
# distributed inter-leg messages, or the centralised satellites' readings and targets, are
# lost). Flat ground. On 2 cores: `hannibal sweep experiments/loss.yaml --in-process`.
name: loss
base: ../scenarios/flat_tripod.yaml
set:
  duration_s: 30
  expect: {no_fall: true}
axes:
  bus.loss: {range: {from: 0, to: 0.5, steps: 6}}
  gait: [tripod, ripple, slow_wave]
  hosting: [distributed, centralised]
seeds: 2
metrics: [distance_ratio, fell, stall_s, lost, bus_utilization, real_time_factor]

# The latency budget of cooperative local control: how much bus latency each gait takes
# before it breaks down (distance/prediction < 0.8, a stall, or a fall). The legs' step
# agents, the coupling between neighbours and the body's lean all cross the bus, so every
# message arrives latency_ms late, plus a random jitter of up to jitter_ms. Flat ground,
# both hostings (distributed: the inter-leg messages late; centralised: the satellites'
# readings and the master's targets late). On 2 cores: `hannibal sweep experiments/latency_budget.yaml --in-process`.
name: latency_budget
base: ../scenarios/flat_tripod.yaml
set:
  duration_s: 30          # slow wave: two periods of start-up, two measured
  expect: {no_fall: true}  # the base's tripod distance and duty checks do not fit every gait
axes:
  bus.latency_ms: [0, 20, 50, 100, 120, 140, 150, 200, 300]
  bus.jitter_ms: [0, 20]
  gait: [tripod, ripple, slow_wave]
  hosting: [distributed, centralised]
seeds: 1
metrics: [distance_ratio, fell, stall_s, max_abs_roll_deg, max_abs_pitch_deg, bus_utilization,
          bus_utilization_peak, latency_p99_us, real_time_factor]

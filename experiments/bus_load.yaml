# Bus load: the bit rate from Hannibal's 100 kbit/s down to 5 kbit/s, for both hostings, on
# flat ground (tripod). Centralised, the satellites' readings and the master's targets
# (54 frames every 100 ms, 25.4 % at 100 kbit/s, docs/contracts.md §7.5) need the bus; the
# distributed network's inter-leg messages hardly use it. Where does each stop walking?
# On 2 cores: `hannibal sweep experiments/bus_load.yaml --in-process`.
name: bus_load
base: ../scenarios/flat_tripod.yaml
set:
  duration_s: 20
  expect: {no_fall: true}
axes:
  bus.bitrate_bps: [100000, 85000, 70000, 50000, 30000, 20000, 10000, 5000]
  hosting: [distributed, centralised]
seeds: 1
metrics: [distance_ratio, fell, stall_s, bus_utilization, bus_utilization_peak, duty_deferrals, dropped, latency_p99_us]

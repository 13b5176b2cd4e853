# The rough course's latency budget with jitter, for every gait and both hostings: the
# points of latency_budget_rough_gaits.yaml (which has no jitter) again with up to 20 ms of
# jitter on every bus message, and 300 ms, the end of the flat sweep's range. Together the
# two files cover latency and jitter x gait x hosting on the course (the tripod alone at
# every latency: latency_budget_rough.yaml). On 2 cores:
# `nice hannibal sweep experiments/latency_budget_rough_jitter.yaml --in-process`.
# `passed` is the course's verdict, which only the tripod can meet (see the gaits file).
name: latency_budget_rough_jitter
base: ../scenarios/rough_course.yaml
axes:
  bus.latency_ms: [0, 20, 100, 300]
  bus.jitter_ms: [20]
  gait: [tripod, ripple, slow_wave]
  hosting: [distributed, centralised]
seeds: 2
metrics: [fell, stall_s, max_abs_roll_deg, max_abs_pitch_deg, behaviour_events.hold.activations,
          behaviour_events.lift_body.activations, latency_p99_us]

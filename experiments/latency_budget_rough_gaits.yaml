# The rough course's latency budget for every gait and both hostings: the obstacle course
# (scenarios/rough_course.yaml) of latency_budget_rough.yaml, with fewer latency points (0,
# the 20 ms that already breaks the distributed tripod, and 100 ms) and no jitter, so that
# the grid of 3 gaits x 2 hostings stays a few minutes on 2 cores:
# `nice hannibal sweep experiments/latency_budget_rough_gaits.yaml --in-process`.
# The course's verdict (`passed`) is for the tripod (all feet past 2.9 m in 55 s); the ripple
# and the slow wave are slower and do not get that far, so compare their distance, tilt
# and behaviours with their own 0 ms row.
name: latency_budget_rough_gaits
base: ../scenarios/rough_course.yaml
axes:
  bus.latency_ms: [0, 20, 100]
  gait: [tripod, ripple, slow_wave]
  hosting: [distributed, centralised]
seeds: 2
metrics: [fell, stall_s, max_abs_roll_deg, max_abs_pitch_deg, behaviour_events.hold.activations,
          behaviour_events.step_high.activations, behaviour_events.lift_body.activations,
          behaviour_events.lean.active_s, latency_p99_us]

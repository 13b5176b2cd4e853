# The latency budget on rough ground: the obstacle course (scenarios/rough_course.yaml:
# blocks of 1.5 and 3 cm, hills, a 10-degree ridge), where the cooperative behaviours
# (step-high, lift-body recruiting over the bus, the body's lean) carry the robot, with
# every bus message latency_ms late plus up to jitter_ms. `passed` is the course's own
# verdict: all feet past its end within 55 s, no fall, roll and pitch within limits.
# Distributed hosting, tripod. On 2 cores: `hannibal sweep experiments/latency_budget_rough.yaml --in-process`.
name: latency_budget_rough
base: ../scenarios/rough_course.yaml
axes:
  bus.latency_ms: [0, 20, 50, 100, 150, 200, 300]
  bus.jitter_ms: [0, 20]
seeds: 2
metrics: [fell, stall_s, max_abs_roll_deg, max_abs_pitch_deg, behaviour_events.step_high.activations,
          behaviour_events.lift_body.activations, behaviour_events.lean.active_s,
          behaviour_events.peer_lost.activations, latency_p99_us]

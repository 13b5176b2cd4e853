# Random frame loss on the obstacle course (scenarios/rough_course.yaml): the cooperative
# rough-terrain messages (holds, step-high's recruitment, find-foothold's holds) lost
# with 0 to 50 % of the frames. Tripod, distributed. `passed` is the course's own verdict.
# On 2 cores: `hannibal sweep experiments/loss_rough.yaml --in-process`.
name: loss_rough
base: ../scenarios/rough_course.yaml
axes:
  bus.loss: {range: {from: 0, to: 0.5, steps: 6}}
seeds: 2
metrics: [distance_ratio, fell, stall_s, max_abs_roll_deg, max_abs_pitch_deg, lost,
          behaviour_events.hold.activations, behaviour_events.lift_body.activations]

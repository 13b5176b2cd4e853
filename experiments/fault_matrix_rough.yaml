# The fault campaign on the rough course (issue 14): the faults of fault_matrix.yaml (the
# same pairs of legs, the wire faults too), at 10 s (on the first blocks) and 25 s (on the
# hills), on scenarios/rough_course.yaml (blocks of 1.5 and 3 cm, hills, a 10-degree
# ridge; 55 s, tripod), plus the fault-free run. `passed` is the course's own verdict (past
# its end, no fall, roll and pitch within limits); the outcome in the README is the
# distance against the fault-free run's. On 2 cores: `hannibal sweep
# experiments/fault_matrix_rough.yaml --in-process` (about 90 s).
name: fault_matrix_rough
base: ../scenarios/rough_course.yaml
axes:
  faults:
    - []
    - [{t: 10, kill: leg_R2}]
    - [{t: 25, kill: leg_R2}]
    - [{t: 10, kill: leg_L1}]
    - [{t: 25, kill: leg_L1}]
    - [{t: 10, pause: leg_L3}]
    - [{t: 25, pause: leg_L3}]
    - [{t: 10, pause: leg_R2}]
    - [{t: 25, pause: leg_R2}]
    - [{t: 10, joint: {leg: L2, joint: lift, kind: locked}}]
    - [{t: 25, joint: {leg: L2, joint: lift, kind: locked}}]
    - [{t: 10, joint: {leg: R1, joint: lift, kind: locked}}]
    - [{t: 25, joint: {leg: R1, joint: lift, kind: locked}}]
    - [{t: 10, joint: {leg: R3, joint: lift, kind: limp}}]
    - [{t: 25, joint: {leg: R3, joint: lift, kind: limp}}]
    - [{t: 10, joint: {leg: L2, joint: lift, kind: limp}}]
    - [{t: 25, joint: {leg: L2, joint: lift, kind: limp}}]
    - [{t: 10, joint: {leg: R1, joint: swing, kind: locked}}]
    - [{t: 25, joint: {leg: R1, joint: swing, kind: locked}}]
    - [{t: 10, joint: {leg: L2, joint: swing, kind: locked}}]
    - [{t: 25, joint: {leg: L2, joint: swing, kind: locked}}]
    - [{t: 10, joint: {leg: L1, joint: extension, kind: limp}}]
    - [{t: 25, joint: {leg: L1, joint: extension, kind: limp}}]
    - [{t: 10, joint: {leg: R2, joint: extension, kind: limp}}]
    - [{t: 25, joint: {leg: R2, joint: extension, kind: limp}}]
    - [{t: 10, sensor: {leg: L1, kind: dead, channel: ankle}}]
    - [{t: 25, sensor: {leg: L1, kind: dead, channel: ankle}}]
    - [{t: 10, sensor: {leg: R2, kind: dead, channel: ankle}}]
    - [{t: 25, sensor: {leg: R2, kind: dead, channel: ankle}}]
    - [{t: 10, sensor: {leg: L2, kind: dead, channel: load}}]
    - [{t: 25, sensor: {leg: L2, kind: dead, channel: load}}]
    - [{t: 10, sensor: {leg: R3, kind: dead, channel: load}}]
    - [{t: 25, sensor: {leg: R3, kind: dead, channel: load}}]
    - [{t: 10, sensor: {leg: R1, kind: stuck, channel: joint_angle}}]
    - [{t: 25, sensor: {leg: R1, kind: stuck, channel: joint_angle}}]
    - [{t: 10, sensor: {leg: L2, kind: stuck, channel: joint_angle}}]
    - [{t: 25, sensor: {leg: L2, kind: stuck, channel: joint_angle}}]
    - [{t: 10, sensor: {leg: R2, kind: noise, channel: joint_angle, value: 0.05}}]
    - [{t: 25, sensor: {leg: R2, kind: noise, channel: joint_angle, value: 0.05}}]
    - [{t: 10, sensor: {leg: L3, kind: noise, channel: joint_angle, value: 0.05}}]
    - [{t: 25, sensor: {leg: L3, kind: noise, channel: joint_angle, value: 0.05}}]
    - [{t: 10, sensor: {leg: L3, kind: bias, channel: ankle, value: 0.004}}]
    - [{t: 25, sensor: {leg: L3, kind: bias, channel: ankle, value: 0.004}}]
    - [{t: 10, sensor: {leg: R2, kind: bias, channel: ankle, value: 0.004}}]
    - [{t: 25, sensor: {leg: R2, kind: bias, channel: ankle, value: 0.004}}]
    - [{t: 10, partition: leg_R2}]
    - [{t: 25, partition: leg_R2}]
    - [{t: 10, partition: leg_L1}]
    - [{t: 25, partition: leg_L1}]
    - [{t: 10, bus: {loss: 0.3}}]
    - [{t: 25, bus: {loss: 0.3}}]
    - [{t: 10, wire: {name: L2.step.hold, kind: cut}}]
    - [{t: 25, wire: {name: L2.step.hold, kind: cut}}]
    - [{t: 10, wire: {name: R1.step.hold, kind: cut}}]
    - [{t: 25, wire: {name: R1.step.hold, kind: cut}}]
    - [{t: 10, wire: {name: L1.ground_contact.contact, kind: stuck, value: 0}}]
    - [{t: 25, wire: {name: L1.ground_contact.contact, kind: stuck, value: 0}}]
    - [{t: 10, wire: {name: R2.ground_contact.contact, kind: stuck, value: 0}}]
    - [{t: 25, wire: {name: R2.ground_contact.contact, kind: stuck, value: 0}}]
seeds: 1
metrics: [distance_ratio, fell, heading_change_deg, fault_latency_s, stall_s,
          max_abs_roll_deg, max_abs_pitch_deg,
          behaviour_events.lame.activations, behaviour_events.masked.activations,
          behaviour_events.peer_lost.activations,
          behaviour_events.ankle_masked.activations, behaviour_events.load_masked.activations,
          behaviour_events.pots_masked.activations]

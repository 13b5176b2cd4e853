# The fault campaign (issue 14): every fault kind on a representative pair of legs, a
# middle leg and a corner leg of the other side (the faults on behaviour wires too: a hold
# cut, a ground contact stuck at 0), each at two onset times (5 s and 10 s), on flat
# ground, tripod, 20 s, plus the fault-free run the outcomes are measured against. Per
# run: distance, fall, the network's recognition latency of the fault (summary.json
# `faults`), the behaviours it started. On 2 cores: `hannibal sweep
# experiments/fault_matrix.yaml --in-process` (about 30 s); the outcome table in the README
# is results.csv against the fault-free run.
name: fault_matrix
base: ../scenarios/flat_tripod.yaml
set:
  duration_s: 20
  expect: {no_fall: true}
axes:
  faults:
    - []
    - [{t: 5, kill: leg_R2}]
    - [{t: 10, kill: leg_R2}]
    - [{t: 5, kill: leg_L1}]
    - [{t: 10, kill: leg_L1}]
    - [{t: 5, pause: leg_L3}]
    - [{t: 10, pause: leg_L3}]
    - [{t: 5, pause: leg_R2}]
    - [{t: 10, pause: leg_R2}]
    - [{t: 5, joint: {leg: L2, joint: lift, kind: locked}}]
    - [{t: 10, joint: {leg: L2, joint: lift, kind: locked}}]
    - [{t: 5, joint: {leg: R1, joint: lift, kind: locked}}]
    - [{t: 10, joint: {leg: R1, joint: lift, kind: locked}}]
    - [{t: 5, joint: {leg: R3, joint: lift, kind: limp}}]
    - [{t: 10, joint: {leg: R3, joint: lift, kind: limp}}]
    - [{t: 5, joint: {leg: L2, joint: lift, kind: limp}}]
    - [{t: 10, joint: {leg: L2, joint: lift, kind: limp}}]
    - [{t: 5, joint: {leg: R1, joint: swing, kind: locked}}]
    - [{t: 10, joint: {leg: R1, joint: swing, kind: locked}}]
    - [{t: 5, joint: {leg: L2, joint: swing, kind: locked}}]
    - [{t: 10, joint: {leg: L2, joint: swing, kind: locked}}]
    - [{t: 5, joint: {leg: L1, joint: extension, kind: limp}}]
    - [{t: 10, joint: {leg: L1, joint: extension, kind: limp}}]
    - [{t: 5, joint: {leg: R2, joint: extension, kind: limp}}]
    - [{t: 10, joint: {leg: R2, joint: extension, kind: limp}}]
    - [{t: 5, sensor: {leg: L1, kind: dead, channel: ankle}}]
    - [{t: 10, sensor: {leg: L1, kind: dead, channel: ankle}}]
    - [{t: 5, sensor: {leg: R2, kind: dead, channel: ankle}}]
    - [{t: 10, sensor: {leg: R2, kind: dead, channel: ankle}}]
    - [{t: 5, sensor: {leg: L2, kind: dead, channel: load}}]
    - [{t: 10, sensor: {leg: L2, kind: dead, channel: load}}]
    - [{t: 5, sensor: {leg: R3, kind: dead, channel: load}}]
    - [{t: 10, sensor: {leg: R3, kind: dead, channel: load}}]
    - [{t: 5, sensor: {leg: R1, kind: stuck, channel: joint_angle}}]
    - [{t: 10, sensor: {leg: R1, kind: stuck, channel: joint_angle}}]
    - [{t: 5, sensor: {leg: L2, kind: stuck, channel: joint_angle}}]
    - [{t: 10, sensor: {leg: L2, kind: stuck, channel: joint_angle}}]
    - [{t: 5, sensor: {leg: R2, kind: noise, channel: joint_angle, value: 0.05}}]
    - [{t: 10, sensor: {leg: R2, kind: noise, channel: joint_angle, value: 0.05}}]
    - [{t: 5, sensor: {leg: L3, kind: noise, channel: joint_angle, value: 0.05}}]
    - [{t: 10, sensor: {leg: L3, kind: noise, channel: joint_angle, value: 0.05}}]
    - [{t: 5, sensor: {leg: L3, kind: bias, channel: ankle, value: 0.004}}]
    - [{t: 10, sensor: {leg: L3, kind: bias, channel: ankle, value: 0.004}}]
    - [{t: 5, sensor: {leg: R2, kind: bias, channel: ankle, value: 0.004}}]
    - [{t: 10, sensor: {leg: R2, kind: bias, channel: ankle, value: 0.004}}]
    - [{t: 5, partition: leg_R2}]
    - [{t: 10, partition: leg_R2}]
    - [{t: 5, partition: leg_L1}]
    - [{t: 10, partition: leg_L1}]
    - [{t: 5, bus: {loss: 0.3}}]
    - [{t: 10, bus: {loss: 0.3}}]
    - [{t: 5, wire: {name: L2.step.hold, kind: cut}}]
    - [{t: 10, wire: {name: L2.step.hold, kind: cut}}]
    - [{t: 5, wire: {name: R1.step.hold, kind: cut}}]
    - [{t: 10, wire: {name: R1.step.hold, kind: cut}}]
    - [{t: 5, wire: {name: L1.ground_contact.contact, kind: stuck, value: 0}}]
    - [{t: 10, wire: {name: L1.ground_contact.contact, kind: stuck, value: 0}}]
    - [{t: 5, wire: {name: R2.ground_contact.contact, kind: stuck, value: 0}}]
    - [{t: 10, wire: {name: R2.ground_contact.contact, kind: stuck, value: 0}}]
seeds: 1
metrics: [distance_ratio, fell, heading_change_deg, fault_latency_s, stall_s,
          behaviour_events.lame.activations, behaviour_events.masked.activations,
          behaviour_events.peer_lost.activations,
          behaviour_events.ankle_masked.activations, behaviour_events.load_masked.activations,
          behaviour_events.pots_masked.activations]

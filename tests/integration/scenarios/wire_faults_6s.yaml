# Integration tests: a short tripod walk with a fault of every kind on behaviour wires,
# each visible in the telemetry (ClusterMatchesInProcess: the cluster applies them in the
# processes that run the wires, at the same ticks and with the same noise as in-process).
name: wire_faults_6s
duration_s: 6
seed: 7
gait: tripod
faults:
  - {t: 1, wire: {name: L1.servo.lift, kind: noise, value: 300}}    # noisy lift targets
  - {t: 1.5, wire: {name: R2.step.hold, kind: delay, value: 4}}
  - {t: 2, wire: {name: R3.servo.swing, kind: cut}}                 # R3's swing target frozen
  - {t: 3, wire: {name: L1.servo.lift, kind: clear}}
  - {t: 4.2, wire: {name: L2.step.hold, kind: stuck, value: 1}}     # every clock held

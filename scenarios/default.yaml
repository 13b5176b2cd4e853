# The default scenario: the whole cluster walking a tripod gait on flat ground.
name: default
duration_s: 20
seed: 1
mode: lockstep
gait: tripod
direction: forward
terrain: []
bus: {bitrate_bps: 100000, duty_cap: 0.30}
expect: {min_distance_m: 0.5, no_fall: true}

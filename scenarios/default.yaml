# The default scenario: the whole cluster walking a tripod gait on flat ground.
name: default
duration_s: 20
seed: 1
mode: lockstep
gait: tripod
direction: forward
terrain: []
bus: {bitrate_bps: 100000, duty_cap: 0.30}
expect: {min_distance_m: 1.0, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 10, duty_factor_tolerance: 0.04}

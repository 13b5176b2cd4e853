# Integration tests: a short tripod walk whose expectations are scaled to 6 sim seconds
# (flat_tripod.yaml expects 1 m over 20 s), so that a healthy run exits 0.
name: tripod_6s
duration_s: 6
seed: 7
gait: tripod
expect: {min_distance_m: 0.3, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 10}

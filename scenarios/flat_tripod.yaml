# Tripod gait (M = 4) on flat ground: duty factor 1/2, the fastest gait.
name: flat_tripod
duration_s: 20
gait: tripod
expect: {min_distance_m: 1.0, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 10, duty_factor_tolerance: 0.04}

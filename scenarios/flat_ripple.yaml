# Ripple gait (M = 6) on flat ground: duty factor 2/3.
name: flat_ripple
duration_s: 30
gait: ripple
expect: {min_distance_m: 0.7, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 10, duty_factor_tolerance: 0.04}

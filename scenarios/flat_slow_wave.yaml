# Slow wave gait (M = 12) on flat ground: duty factor 5/6, the slowest gait.
name: flat_slow_wave
duration_s: 40
gait: slow_wave
expect: {min_distance_m: 0.3, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 10, duty_factor_tolerance: 0.04}

# Stand: oscillators stopped, all six legs supporting.
name: stand
duration_s: 10
gait: stand
expect: {min_distance_m: -0.01, max_distance_m: 0.01, no_fall: true, max_abs_roll_deg: 1, max_abs_pitch_deg: 1}

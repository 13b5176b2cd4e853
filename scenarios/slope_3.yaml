# Figure 17, below the 5° threshold: tripod gait straight up a 3° slope (flat ground, the
# slope from x = 0.5 m over 1.0 m, then a flat top). The legs stay vertical, the body
# follows the slope and does not lean.
name: slope_3
duration_s: 30
gait: tripod
terrain:
  - {type: slope, x: 0.5, length: 1.0, angle_deg: 3}
expect: {min_distance_m: 1.8, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 6}

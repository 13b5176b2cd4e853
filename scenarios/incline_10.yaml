# Figure 17, incline row: tripod gait straight up a 10° slope (flat ground, the slope from
# x = 0.5 m over 1.0 m, then a flat top). The spine keeps the legs vertical and the body
# leans forward (nose down relative to the slope) while on it.
name: incline_10
duration_s: 30
gait: tripod
terrain:
  - {type: slope, x: 0.5, length: 1.0, angle_deg: 10}
expect: {min_distance_m: 1.8, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 15}

# Figure 17, decline row: tripod gait straight down a 15° slope (flat ground, the slope
# from x = 0.5 m over 1.0 m, then flat ground below). The spine keeps the legs vertical and
# the body leans back (nose up relative to the slope) while on it.
name: decline_15
duration_s: 40
gait: tripod
terrain:
  - {type: slope, x: 0.5, length: 1.0, angle_deg: -15}
expect: {min_distance_m: 1.8, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 20}

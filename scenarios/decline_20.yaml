# Figure 17, decline row at its limit: tripod gait straight down a 20° slope (flat ground,
# the slope from x = 0.5 m over 1.0 m, then flat ground below). A foot that lands more than
# 7 cm past the slope's edge is h/4 below the flat, as in a hole; find-foothold's search
# then finds the ground falling evenly ahead (a slope, not a cliff) and the foot stands on
# it. The spine keeps the legs vertical and the body leans back while on it.
name: decline_20
duration_s: 40
gait: tripod
terrain:
  - {type: slope, x: 0.5, length: 1.0, angle_deg: -20}
expect: {min_distance_m: 1.8, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 20}

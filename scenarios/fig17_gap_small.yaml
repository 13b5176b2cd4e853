# Figure 17, gap row: a 3 cm trench (about a foot and a half wide) across the path. A foot
# that steps into it finds no ground (step-in-hole), find-foothold searches for another
# foothold while the other legs wait (figure 13): ground behind the trench, then ahead of
# it, close enough together for a narrow gap; the foot stands ahead and the robot crosses.
name: fig17_gap_small
duration_s: 20
gait: tripod
terrain:
  - {type: gap, x: 0.6, width: 0.03}
expect: {min_distance_m: 1.0, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 10}

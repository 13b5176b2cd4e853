# Figure 17, gap row at its middle: a 7 cm trench across the path (between one foot and 3/4
# of a stride). A foot that lands in it finds no ground where it expected some
# (step-in-hole): find-foothold searches forward, back and sideways while the step agent
# holds the others (figure 13), and the robot walks on across.
name: fig17_gap_medium
duration_s: 30
gait: tripod
terrain:
  - {type: gap, x: 0.6, width: 0.07}
expect: {min_distance_m: 0.9, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 10}

# Figure 17, small obstacle row below its minimum: a 1.5 cm block (under h/4) across the
# left feet's track. The normal step (2 cm) clears it: crossed with no step-high.
name: fig17_box_small
duration_s: 20
gait: tripod
terrain:
  - {type: box, x: 0.5, y: 0.17, length: 0.08, width: 0.06, height: 0.015}
expect: {min_distance_m: 1.0, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 10}

# Figure 17, medium obstacle row at its top: an 8 cm block (just under 5h/6) across the left
# feet's track. Step-high lifts the foot, still colliding above h/3 it recruits the
# lift-body agents of the other legs over the bus, which raise the body (figure 14); crossed.
name: fig17_box_medium_8cm
duration_s: 20
gait: tripod
terrain:
  - {type: box, x: 0.5, y: 0.17, length: 0.08, width: 0.06, height: 0.08}
expect: {min_distance_m: 1.0, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 15}

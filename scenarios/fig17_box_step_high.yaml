# Figure 17, small obstacle row: a 3 cm block (h/4 .. h/3) across the left feet's track.
# The swinging foot hits it, step-high lifts it over (figure 14); no lift-body.
name: fig17_box_step_high
duration_s: 20
gait: tripod
terrain:
  - {type: box, x: 0.5, y: 0.17, length: 0.08, width: 0.06, height: 0.03}
expect: {min_distance_m: 1.0, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 10}

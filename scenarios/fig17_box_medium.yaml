# Figure 17, medium obstacle row: a 6 cm block (h/3 .. 5h/6) across the left feet's track.
# Step-high lifts the foot, still colliding above h/3 it recruits the lift-body agents of
# the other legs over the bus, which raise the body (figure 14); crossed.
name: fig17_box_medium
duration_s: 20
gait: tripod
terrain:
  - {type: box, x: 0.5, y: 0.17, length: 0.08, width: 0.06, height: 0.06}
# The body pitches up to about 13° while it climbs onto and off the block.
expect: {min_distance_m: 1.0, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 15}

# Figure 17, large obstacle row: a 12 cm box (over 5h/6), 1 m wide, 0.3 m long, its face
# 0.5 m ahead. Step-high raises the foot as high as it goes and lift-body raises the body,
# but the foot still collides with the face and makes no headway: too large (figure 15).
# The leg gives the step up and alerts the body's backup agent over the bus, which walks the
# robot backwards turning away from the side that hit first, then on again. Never climbed.
name: fig17_box_large
duration_s: 20
gait: tripod
terrain:
  - {type: box, x: 0.5, y: 0, length: 0.3, width: 1.0, height: 0.12}
expect: {max_distance_m: 0.45, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 15}

# Figure 17, gap row: a 12 cm trench (wider than 3/4 stride) across the path: not crossed,
# no fall. A foot that steps into it finds no ground (step-in-hole); find-foothold measures
# the hole (ground behind it, then ahead) while the other legs wait, finds the nearest
# ground on its two sides further apart than a narrow gap allows (or none ahead within the
# leg's reach), and treats it as a cliff: the foot steps back to where it stood and the
# backup agent walks the robot back, turning away (figure 15).
name: fig17_gap_wide
duration_s: 20
gait: tripod
terrain:
  - {type: gap, x: 0.6, width: 0.12}
expect: {max_distance_m: 0.55, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 10}

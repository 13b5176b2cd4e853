# Walk straight, then turn left (positive turn: the left legs shorten their stride).
name: turn_left
duration_s: 20
gait: tripod
commands:
  - {t: 4, turn: 0.5}
expect: {min_heading_change_deg: 45, no_fall: true}

# Turn right on the spot (turn = -1: the right legs reverse their stride).
name: turn_right
duration_s: 20
gait: tripod
turn: -1
expect: {min_heading_change_deg: -45, no_fall: true}

# Figure 17, cliff row: the ground ends 0.45 m ahead of the body's centre and goes on 5 cm
# lower (over h/4). A front foot finds no foothold (step-in-hole, or ground a drop below),
# find-foothold searches ahead; with nothing within reach the cliff sensor steps the leg
# back to where it stood and alerts the backup agent over the bus, which walks the robot
# backwards turning away (figure 15). It never walks off the edge.
name: fig17_cliff
duration_s: 20
gait: tripod
terrain:
  - {type: cliff, x: 0.45, depth: 0.05}
expect: {max_distance_m: 0.4, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 10}

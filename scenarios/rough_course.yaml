# The obstacle course (issue: rough terrain): the tripod gait over what the simulated
# Hannibal crosses reliably, one after another. A 1.5 cm block under the left feet (the
# normal step clears it), a 3 cm block (step-high), §8.3's natural terrain (hills of 1 cm),
# then a 10° ridge: up 5 cm over 0.3 m, a flat top, and down again (the body leans forward,
# then back). It ends on flat ground 2.7 m ahead; the robot must be past it, all six feet,
# within the duration and without a fall. Gaps, higher blocks and cliffs are not on it yet
# (see the figure-17 table in the README).
name: rough_course
duration_s: 55
gait: tripod
terrain:
  - {type: box, x: 0.4, y: 0.17, length: 0.08, width: 0.06, height: 0.015}
  - {type: box, x: 0.8, y: 0.17, length: 0.08, width: 0.06, height: 0.03}
  - {type: hills, x: 1.2, length: 0.6, width: 1.0, amplitude: 0.01, wavelength: 0.5}
  - {type: slope, x: 1.9, length: 0.3, angle_deg: 10}
  - {type: slope, x: 2.4, length: 0.3, angle_deg: -10}
expect: {no_fall: true, min_distance_m: 2.9, max_abs_roll_deg: 10, max_abs_pitch_deg: 15}

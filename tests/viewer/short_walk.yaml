# The browser test's run: two seconds of tripod onto a 3 cm box (201 ticks; a foot steps
# high on it: a behaviour event), with one command and one fault for the timeline's markers.
name: viewer_short_walk
duration_s: 2
gait: tripod
terrain:
  - {type: box, x: 0.25, y: 0, length: 0.1, width: 0.4, height: 0.03}
commands:
  - {t: 1, turn: 0.2}
faults:
  - {t: 1.5, sensor: {leg: L1, kind: dead, channel: ankle}}
expect:
  no_fall: true

# The browser test's run: two seconds of tripod towards a low box (201 ticks).
name: viewer_short_walk
duration_s: 2
gait: tripod
terrain:
  - {type: box, x: 0.35, y: 0, length: 0.1, width: 0.4, height: 0.015}
expect:
  no_fall: true

t: 6
sensor:
  leg: L3
  kind: noise
  channel: load
  value: 0.5

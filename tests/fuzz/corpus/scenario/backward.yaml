# Backward walking: AEP and PEP swap, the body moves along -x.
name: backward
duration_s: 20
gait: tripod
direction: backward
expect: {max_distance_m: -0.8, no_fall: true}

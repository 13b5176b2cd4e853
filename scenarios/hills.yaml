# Tripod gait (M = 4) over low hills (paper §8.3, natural terrain): undulating ground up to
# 1 cm high with crests about 0.5 m apart, starting just ahead of the front feet and
# reaching past where 20 s of walking ends.
name: hills
duration_s: 20
gait: tripod
terrain:
  - {type: hills, x: 0.3, length: 2.0, width: 1.0, amplitude: 0.01, wavelength: 0.5}
expect: {no_fall: true, min_distance_m: 0.8, max_abs_roll_deg: 10, max_abs_pitch_deg: 10}

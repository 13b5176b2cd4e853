# Figure 11: the speed command changes the oscillator frequency; coupling agents re-phase
# the legs. Slow wave, then ripple, then tripod, then back to slow wave.
name: gait_transitions
duration_s: 40
gait: slow_wave
commands:
  - {t: 10, gait: ripple}
  - {t: 20, gait: tripod}
  - {t: 30, gait: slow_wave}
expect: {min_distance_m: 0.8, no_fall: true, max_abs_roll_deg: 10, max_abs_pitch_deg: 10}

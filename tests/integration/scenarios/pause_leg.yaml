# A leg paused by the scenario from t = 1 s to t = 4 s (test_kill_matrix.cpp kills it from
# outside while it is paused). 5 sim s of tripod, no expectations.
name: pause_leg
duration_s: 5
gait: tripod
faults:
  - {t: 1, pause: leg_L3}
  - {t: 4, resume: leg_L3}

# Fault injection: the right middle leg's process is killed mid-walk and restarted. The
# leg holds its last command while absent; the other five keep walking.
name: kill_leg
duration_s: 16
gait: tripod
faults:
  - {t: 5, kill: leg_R2}
  - {t: 10, restart: leg_R2}
expect: {min_distance_m: 0.3}

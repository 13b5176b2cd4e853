# l
faults:
? - {t: 5,kill: leg_R2}
  - {}

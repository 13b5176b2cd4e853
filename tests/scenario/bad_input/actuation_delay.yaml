name: bad_actuation_delay
lockstep:
  actuation_delay_ticks: 2

name: rt
lockstep:
  realtime_priority: 100

# Burst loss on the bus (Gilbert-Elliott: a frame sends the bus into its bad state with
# probability p_enter, out of it with p_exit, so bursts last 1/p_exit frames on average and
# every frame in one is lost). Same mean loss, longer bursts: does the network suffer the
# bursts more than random loss (experiments/loss.yaml), and do the heartbeats declare live
# legs lost? Flat ground, tripod, both hostings.
# On 2 cores: `hannibal sweep experiments/burst_loss.yaml --in-process` (about 2 minutes).
name: burst_loss
base: ../scenarios/flat_tripod.yaml
set:
  duration_s: 30
  expect: {no_fall: true}
axes:
  bus.burst.p_enter: [0.02, 0.05, 0.1]
  bus.burst.p_exit: [1, 0.25, 0.1]
  hosting: [distributed, centralised]
seeds: 2
metrics: [distance_ratio, fell, stall_s, lost, behaviour_events.peer_lost.activations, behaviour_events.lame.activations]

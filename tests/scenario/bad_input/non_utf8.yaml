name: ok
terrain: []
seed: 1 # café

name: inf
bus:
  loss: -.inf

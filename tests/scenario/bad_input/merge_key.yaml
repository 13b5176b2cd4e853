name: merge
bus:
  <<: {loss: 0.1}

name: alias
bus: {loss: 0.1}
expect: *fast

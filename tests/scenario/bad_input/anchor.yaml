name: anchors
bus: &fast {loss: 0.1}

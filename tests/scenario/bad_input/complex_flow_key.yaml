name: flowkey
bus: {[loss]: 0.1}

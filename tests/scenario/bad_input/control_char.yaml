name: ok
gait: tripod

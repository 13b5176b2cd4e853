name: nullkey
~: 3

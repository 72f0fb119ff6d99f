board: loopback
tracker:
  iterations: 4
  iterations: 9

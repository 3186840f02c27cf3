perception:
  kshp: 1.5
sensor:
  source: sim
  sim:
    rate: 0

robot:
  description: robots/panda.yaml

robot:
  description: /
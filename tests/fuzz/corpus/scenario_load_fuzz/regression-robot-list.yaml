description: x
robot: 
      - {t: 0.0, xyz: [0.3, 0.3, 0.3]}

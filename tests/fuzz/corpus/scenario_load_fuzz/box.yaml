description: x
robot: ../robots/panda.yaml
duration_s: 2.0
obstacles:
  - name: b
    shape: box
    half_extents_m: [0.1, 0.1, 0.1]
    path:
      - {t: 0.0, xyz: [0.3, 0.3, 0.3]}

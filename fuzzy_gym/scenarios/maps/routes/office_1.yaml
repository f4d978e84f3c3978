# The office map from north_0 to south_5 (drawn by benchmarks/draw_maps.py)
name: office_1
map: ../office.yaml
robot:
  radius: 0.2
  start: [-6.50, 9.10, -0.123]
goal: [27.50, 4.90]
max_steps: 3000

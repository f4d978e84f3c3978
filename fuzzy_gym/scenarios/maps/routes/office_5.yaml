# The office map from south_1 to north_3 (drawn by benchmarks/draw_maps.py)
name: office_5
map: ../office.yaml
robot:
  radius: 0.2
  start: [0.25, 4.90, 0.357]
goal: [11.50, 9.10]
max_steps: 3000

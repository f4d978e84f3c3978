# The office map from corridor_s to north_4 (drawn by benchmarks/draw_maps.py)
name: office_4
map: ../office.yaml
robot:
  radius: 0.2
  start: [10.50, -3.50, 1.064]
goal: [17.50, 9.10]
max_steps: 3000

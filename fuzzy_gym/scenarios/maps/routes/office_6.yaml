# The office map from corridor_w to open_plan (drawn by benchmarks/draw_maps.py)
name: office_6
map: ../office.yaml
robot:
  radius: 0.2
  start: [-8.00, 7.00, 0.174]
goal: [29.00, 13.50]
max_steps: 3000

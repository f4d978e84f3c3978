# The office map from south_0 to open_plan (drawn by benchmarks/draw_maps.py)
name: office_2
map: ../office.yaml
robot:
  radius: 0.2
  start: [-6.25, 4.90, 0.239]
goal: [29.00, 13.50]
max_steps: 3000

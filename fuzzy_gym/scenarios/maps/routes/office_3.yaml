# The office map from north_2 to south_4 (drawn by benchmarks/draw_maps.py)
name: office_3
map: ../office.yaml
robot:
  radius: 0.2
  start: [5.50, 9.10, -0.261]
goal: [21.25, 4.90]
max_steps: 3000

# The warehouse map from office to aisle_7_n (drawn by benchmarks/draw_maps.py)
name: warehouse_1
map: ../warehouse.yaml
robot:
  radius: 0.2
  start: [-13.50, 2.00, 0.543]
goal: [24.60, 25.00]
max_steps: 3000

# The warehouse map from aisle_1_s to aisle_6_n (drawn by benchmarks/draw_maps.py)
name: warehouse_6
map: ../warehouse.yaml
robot:
  radius: 0.2
  start: [-5.40, 10.00, 0.54]
goal: [19.60, 25.00]
max_steps: 3000

# The warehouse map from aisle_3_n to aisle_4_s (drawn by benchmarks/draw_maps.py)
name: warehouse_4
map: ../warehouse.yaml
robot:
  radius: 0.2
  start: [4.60, 25.00, -1.249]
goal: [9.60, 10.00]
max_steps: 3000

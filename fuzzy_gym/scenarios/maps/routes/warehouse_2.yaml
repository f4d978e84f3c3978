# The warehouse map from dock_e to aisle_0_n (drawn by benchmarks/draw_maps.py)
name: warehouse_2
map: ../warehouse.yaml
robot:
  radius: 0.2
  start: [28.00, 3.00, 2.621]
goal: [-10.40, 25.00]
max_steps: 3000

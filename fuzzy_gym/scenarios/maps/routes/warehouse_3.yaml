# The warehouse map from cross_w to dock_e (drawn by benchmarks/draw_maps.py)
name: warehouse_3
map: ../warehouse.yaml
robot:
  radius: 0.2
  start: [-15.50, 17.50, -0.322]
goal: [28.00, 3.00]
max_steps: 3000

# The warehouse map from dock_w to cross_e (drawn by benchmarks/draw_maps.py)
name: warehouse_5
map: ../warehouse.yaml
robot:
  radius: 0.2
  start: [-4.00, 3.00, 0.388]
goal: [31.50, 17.50]
max_steps: 3000

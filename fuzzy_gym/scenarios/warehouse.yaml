# A warehouse of 50 x 30 m: rack rows with aisles, a loading area.
# map_server format, 5 cm cells, drawn by benchmarks/draw_maps.py; from office to aisle_7_n
name: warehouse
map: maps/warehouse.yaml
robot:
  radius: 0.2
  start: [-13.50, 2.00, 0.543]
goal: [24.60, 25.00]
max_steps: 3000

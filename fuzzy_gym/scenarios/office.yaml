# An office floor of 40 x 24 m: rooms off two corridors, 1 m doors, desks.
# map_server format, 5 cm cells, drawn by benchmarks/draw_maps.py; from north_0 to south_5
name: office
map: maps/office.yaml
robot:
  radius: 0.2
  start: [-6.50, 9.10, -0.123]
goal: [27.50, 4.90]
max_steps: 3000

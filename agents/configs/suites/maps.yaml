# The bundled occupancy-grid maps (map_server YAML + PNG, 5 cm cells, drawn like SLAM output:
# thick walls, askew partitions, speckle, unknown space outside), six routes on each, far
# apart: on the office floor between rooms on either side of the corridors, through their
# 1 m doors; in the warehouse between the loading area, the office and the rack aisles.
description: occupancy-grid maps (office floor, warehouse), six routes each
scenarios:
  - fuzzy_gym/scenarios/maps/routes/office_1.yaml
  - fuzzy_gym/scenarios/maps/routes/office_2.yaml
  - fuzzy_gym/scenarios/maps/routes/office_3.yaml
  - fuzzy_gym/scenarios/maps/routes/office_4.yaml
  - fuzzy_gym/scenarios/maps/routes/office_5.yaml
  - fuzzy_gym/scenarios/maps/routes/office_6.yaml
  - fuzzy_gym/scenarios/maps/routes/warehouse_1.yaml
  - fuzzy_gym/scenarios/maps/routes/warehouse_2.yaml
  - fuzzy_gym/scenarios/maps/routes/warehouse_3.yaml
  - fuzzy_gym/scenarios/maps/routes/warehouse_4.yaml
  - fuzzy_gym/scenarios/maps/routes/warehouse_5.yaml
  - fuzzy_gym/scenarios/maps/routes/warehouse_6.yaml

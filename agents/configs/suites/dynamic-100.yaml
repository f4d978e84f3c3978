# The 100 maps of generated-100 (seeds 0..99, 10 obstacles, 30 % concave), each with 1-3
# events: walls that appear across the route from the start to the goal when the robot
# comes within 3 m of them, always leaving the goal reachable (named dynamic_<seed>).
description: 100 generated maps with 1-3 events
generated: {n: 100, seed: 0, n_obstacles: 10, concave_fraction: 0.3, n_events: [1, 3]}

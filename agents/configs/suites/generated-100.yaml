# 100 procedural maps (fuzzy_gym.generate_scenario with seeds 0..99): 10 obstacles,
# 30 % of them concave (U, L, C shapes), every gap passable.
description: 100 generated maps
generated: {n: 100, seed: 0, n_obstacles: 10, concave_fraction: 0.3}

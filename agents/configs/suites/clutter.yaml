# Dense fields of convex obstacles with narrow (>= 0.6 m) passable gaps.
description: dense convex clutter
scenarios: [clutter_a, clutter_b]

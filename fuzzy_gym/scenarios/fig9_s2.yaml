# The paper's Fig. 9, start s2: the same field of concave obstacles (U, L and
# C shapes) and goal G as fig9_s1.yaml, but s2 starts in the far corner
# (1.5, 1.5), with the whole field between it and G: a long path threading
# several concave obstacles, any of which can trap a purely local method.
name: fig9_s2
arena: [0, 0, 20, 20]
robot:
  radius: 0.2
  start: [1.5, 1.5, 0.0]
goal: [17.0, 14.0]
goal_tolerance: 0.3
obstacles:
  - [[13, 12], [13, 16], [10, 16], [10, 15.6], [12.6, 15.6], [12.6, 12.4], [10, 12.4], [10, 12]]  # C, pocket opens west
  - [[3, 3], [7, 3], [7, 3.5], [3.5, 3.5], [3.5, 7], [3, 7]]                                   # L
  - [[7.5, 4.5], [10.5, 4.5], [10.5, 8], [10, 8], [10, 5], [8, 5], [8, 8], [7.5, 8]]           # U, opens north
  - [[13.5, 8.5], [13.5, 5], [14, 5], [14, 8], [16, 8], [16, 5], [16.5, 5], [16.5, 8.5]]       # U, opens south
  - [[2, 9], [6, 9], [6, 9.5], [2.5, 9.5], [2.5, 12], [2, 12]]                                 # L
  - [[16, 10], [19, 10], [19, 10.5], [16.5, 10.5], [16.5, 12], [16, 12]]                       # L
  - [[15, 17], [17.5, 17], [17.5, 18.5], [15, 18.5]]                                           # convex
  - [[5, 16], [8, 17], [5.5, 18.5]]                                                            # convex
  - [[11, 1], [13, 1], [13, 1.4], [11.4, 1.4], [11.4, 2.6], [13, 2.6], [13, 3], [11, 3]]       # C, opens east
max_steps: 3000

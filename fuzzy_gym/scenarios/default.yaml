# Open field with a few convex obstacles between start and goal.
name: default
arena: [0, 0, 20, 20]
robot:
  radius: 0.2
  start: [2.0, 2.0, 0.0]
goal: [17.5, 17.0]
goal_tolerance: 0.3
obstacles:
  - [[5, 4], [8, 4], [8, 7], [5, 7]]
  - [[11, 9], [14, 10], [12.5, 13]]
  - [[4, 12], [7, 11], [8, 14], [5, 15.5]]
  - [[14, 3], [17, 3.5], [16, 6]]
  - [[9, 15.5], [12, 15.5], [12, 17.5], [9, 17.5]]
max_steps: 2000

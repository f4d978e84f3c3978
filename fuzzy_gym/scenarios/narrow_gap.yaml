# One wall (0.4 m thick) across the whole arena at x = 10 with a single gap of
# 0.55 m, only slightly wider than the robot diameter (0.4 m) + 0.1 m. The
# gap is far from the straight start-goal line, so the robot must find it and
# thread it: tests passage detection, clearance near contact and the lidar
# at short range.
name: narrow_gap
arena: [0, 0, 20, 20]
robot:
  radius: 0.2
  start: [3.0, 3.0, 0.0]
goal: [17.0, 10.0]
goal_tolerance: 0.3
obstacles:
  - [[9.8, 0], [10.2, 0], [10.2, 14.725], [9.8, 14.725]]
  - [[9.8, 15.275], [10.2, 15.275], [10.2, 20], [9.8, 20]]
max_steps: 3000

# A serpentine corridor: three walls (0.3 m thick) leave 2 m wide lanes and
# 1.5 m wide openings at alternate ends, so the way from the start (bottom
# lane, west end) to the goal (top lane, west end) takes six 90-degree turns
# and runs away from the goal half the time. Tests long detours and
# wall following.
name: corridor
arena: [0, 0, 20, 10]
robot:
  radius: 0.2
  start: [1.5, 1.0, 0.0]
goal: [1.5, 8.5]
goal_tolerance: 0.3
obstacles:
  - [[0, 2], [18.5, 2], [18.5, 2.3], [0, 2.3]]
  - [[1.5, 4.3], [20, 4.3], [20, 4.6], [1.5, 4.6]]
  - [[0, 6.6], [18.5, 6.6], [18.5, 6.9], [0, 6.9]]
max_steps: 4000

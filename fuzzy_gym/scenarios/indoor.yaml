# The paper's Fig. 4 (indoor): the goal sits inside a room, a concave wall
# (one polygon, 0.3 m thick) with a single 1.2 m door on its west side, and
# three convex obstacles stand outside. The start is south-west of the room,
# so the straight line to the goal meets the room's closed south-west corner:
# the robot must go round to the door. Tests concave-obstacle handling
# (pymunk gets convex parts, not the hull that would seal the door).
name: indoor
arena: [0, 0, 20, 20]
robot:
  radius: 0.2
  start: [2.0, 3.0, 0.0]
goal: [14.0, 14.0]
goal_tolerance: 0.3
obstacles:
  # the room: outer box (11, 11)-(17, 17), door from y = 13.4 to 14.6 on the west wall
  - [[11, 14.6], [11, 17], [17, 17], [17, 11], [11, 11], [11, 13.4], [11.3, 13.4],
     [11.3, 11.3], [16.7, 11.3], [16.7, 16.7], [11.3, 16.7], [11.3, 14.6]]
  - [[5, 7], [8, 6], [7, 9]]
  - [[3, 13], [6, 13], [6, 15], [3, 15]]
  - [[12, 4], [15, 3.5], [16.5, 6], [14, 7.5], [11.5, 6.5]]
max_steps: 3000

# A trap that appears around the goal's direct approach: when the robot, driving
# straight at the goal, comes within 3 m of it, a U-shaped obstacle (3 x 6 m, walls
# 0.4 m thick) appears with its mouth toward the robot and its closed side toward the
# goal: the straight way now leads into a local minimum.
name: trap_appears
arena: [0, 0, 20, 20]
robot:
  radius: 0.2
  start: [3.0, 10.0, 0.0]
goal: [15.0, 10.0]
events:
  - {add: [[9, 7], [12, 7], [12, 13], [9, 13], [9, 12.6], [11.6, 12.6], [11.6, 7.4], [9, 7.4]], when_near: 3.0}
max_steps: 3000

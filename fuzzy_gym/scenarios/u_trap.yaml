# A U-shaped trap whose opening faces the start: the straight line to the
# goal leads into the pocket and against its back wall (the classic local minimum of potential fields).
name: u_trap
arena: [0, 0, 20, 20]
robot:
  radius: 0.2
  start: [3.0, 10.0, 0.0]
goal: [17.0, 10.0]
goal_tolerance: 0.3
obstacles:
  - [[6, 6], [12, 6], [12, 14], [6, 14], [6, 13.4], [11.4, 13.4], [11.4, 6.6], [6, 6.6]]
max_steps: 3000

# Start deep inside a U pocket whose opening faces away from the goal: the robot
# faces the pocket's back wall with the goal right behind it, and must first
# drive away from the goal to get out (potential fields stall at the back wall).
name: start_in_pocket
arena: [0, 0, 20, 20]
robot:
  radius: 0.2
  start: [10.0, 10.0, 0.0]
goal: [17.0, 10.0]
goal_tolerance: 0.3
obstacles:
  # U: x 6..12, y 6..14, back wall x 11.4..12 toward the goal, open on the left
  - [[6, 6], [12, 6], [12, 14], [6, 14], [6, 13.4], [11.4, 13.4], [11.4, 6.6], [6, 6.6]]
max_steps: 3000

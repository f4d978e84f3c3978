# Goal inside a U pocket whose opening faces away from the start: the straight
# line to the goal hits the pocket's back wall, and the robot has to go around
# the U and enter from the far side (potential fields stall against the back wall).
name: goal_in_pocket
arena: [0, 0, 20, 20]
robot:
  radius: 0.2
  start: [3.0, 10.0, 0.0]
goal: [11.0, 10.0]
goal_tolerance: 0.3
obstacles:
  # U: x 8..14, y 6..14, back wall x 8..8.6 toward the start, open on the right
  - [[8, 6], [14, 6], [14, 6.6], [8.6, 6.6], [8.6, 13.4], [14, 13.4], [14, 14], [8, 14]]
max_steps: 3000

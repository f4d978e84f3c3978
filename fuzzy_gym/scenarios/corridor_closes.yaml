# A corridor that closes ahead of the robot: two walls (0.3 m thick) make a 3.4 m wide
# corridor on the straight way from the start to the goal; when the robot comes within 3 m
# of its middle, a wall shuts it (2 cm short of the side walls, far narrower than the
# robot). The planner learns of it at once (the env's obstacles) and must back out and go
# round the corridor's outside.
name: corridor_closes
arena: [0, 0, 20, 20]
robot:
  radius: 0.2
  start: [2.0, 10.0, 0.0]
goal: [18.0, 10.0]
obstacles:
  - [[4, 8], [16, 8], [16, 8.3], [4, 8.3]]
  - [[4, 11.7], [16, 11.7], [16, 12], [4, 12]]
events:
  - {add: [[10, 8.32], [10.3, 8.32], [10.3, 11.68], [10, 11.68]], when_near: 3.0}
max_steps: 3000

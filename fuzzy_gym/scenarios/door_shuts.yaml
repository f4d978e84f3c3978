# Doors that shut: the robot starts in a first room (x < 5) and leaves it by its door; the
# door shuts behind it (fired when the robot's centre touches the doorway, it waits until
# the robot is clear of it). Beyond, a wall at x = 12 has two doors; the near one, on the
# straight way to the goal, shuts when the robot comes within 3 m of it, so the robot
# must cross the hall to the far one.
name: door_shuts
arena: [0, 0, 20, 20]
robot:
  radius: 0.2
  start: [2.5, 10.0, 0.0]
goal: [17.0, 6.0]
obstacles:
  - [[5, 0], [5.3, 0], [5.3, 9.2], [5, 9.2]]
  - [[5, 10.8], [5.3, 10.8], [5.3, 20], [5, 20]]
  - [[12, 0], [12.3, 0], [12.3, 5.4], [12, 5.4]]
  - [[12, 7], [12.3, 7], [12.3, 15.4], [12, 15.4]]
  - [[12, 17], [12.3, 17], [12.3, 20], [12, 20]]
events:
  - {add: [[5, 9.22], [5.3, 9.22], [5.3, 10.78], [5, 10.78]], when_near: 0.1}
  - {add: [[12, 5.42], [12.3, 5.42], [12.3, 6.98], [12, 6.98]], when_near: 3.0}
max_steps: 3000

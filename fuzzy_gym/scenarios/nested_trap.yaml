# Nested U traps: a small U inside a bigger U, both opening toward the start and
# with the goal behind their back walls. Escaping the inner pocket only leads into
# the outer one; a local planner (potential field) stalls in the inner pocket.
name: nested_trap
arena: [0, 0, 20, 20]
robot:
  radius: 0.2
  start: [2.0, 10.0, 0.0]
goal: [18.0, 10.0]
goal_tolerance: 0.3
obstacles:
  # outer U: x 7..15, y 4..16, open on the left
  - [[7, 4], [15, 4], [15, 16], [7, 16], [7, 15.4], [14.4, 15.4], [14.4, 4.6], [7, 4.6]]
  # inner U: x 9.5..13, y 7.5..12.5, open on the left
  - [[9.5, 7.5], [13, 7.5], [13, 12.5], [9.5, 12.5], [9.5, 11.9], [12.4, 11.9], [12.4, 8.1], [9.5, 8.1]]
max_steps: 4000

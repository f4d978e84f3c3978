# Local-minimum traps: U pockets between start and goal, nested pockets, and start
# or goal inside a pocket that opens away from the other. Potential fields stall here.
description: U traps and pockets (local minima of potential fields)
scenarios: [u_trap, nested_trap, start_in_pocket, goal_in_pocket]

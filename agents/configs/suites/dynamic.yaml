# Obstacles that appear during the episode (scenario events): a corridor that closes ahead
# of the robot, doors that shut (behind it and ahead of it), a trap that appears around the
# goal's direct approach. The planner learns of each obstacle when it appears.
description: obstacles that appear during the episode (events)
scenarios: [corridor_closes, door_shuts, trap_appears]

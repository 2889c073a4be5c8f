# @package agent
# What every map agent shares (FBE and the scorer agents, conf/agent/base/scorer_agent.yaml): the
# planner and its re-use, when a goal voxel counts as found and where to STOP, the search-protocol
# options (conf/protocol/), the robot's step. Not an agent on its own.
planner: ${planner}
field_every: 4            # steps a path field is reused before re-planning on the new map
p_stop: 0.6               # a goal voxel with p >= p_stop counts as found
stop_distance: 0.8        # m, STOP this close to the found goal (success needs <= 1.0)
goal_reached: 0.3         # m, a navigation goal counts as reached
block_stalled_passage: ${protocol.block_stalled_passage}  # true: the progress watchdog also blocks the passage it gave up on
approach_guard: ${protocol.approach_guard}  # keep approaching a found voxel while p >= p_stop (else: the most probable)
stop_at_rejected: ${protocol.stop_at_rejected}  # STOP near a found goal also after its approach was given up
stop_in_view: ${protocol.stop_in_view}  # STOP only where the map has the found voxel in view (else walk to such a cell)
approach_reach: ${protocol.approach_reach}  # m: also approach a found goal to within this reach when the near ring is out of reach
detection_target: ${protocol.detection_target}  # a detector score that makes a frame's goal pixels a found goal
approach_sources: ${protocol.approach_sources}  # any | explored: the ring cells the approach to a found goal plans to
confirm_stop: ${protocol.confirm_stop}  # frames: within reach, STOP only on a frame detecting the goal there (null: STOP at once)
forward_step: ${sim.forward_step}
turn_deg: ${sim.turn_deg}
seed: 0

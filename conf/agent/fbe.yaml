# Frontier-based exploration: nearest frontier cluster on the 2D map, approach on detection.
_target_: polo.agents.map_agent.FrontierAgent
name: fbe
planner: ${planner}
replan_every: 20          # steps between goal re-selection
field_every: 4            # steps a path field is reused before re-planning on the new map
p_stop: 0.6               # a goal voxel with p >= p_stop counts as found
stop_distance: 0.8        # m
goal_reached: 0.3         # m
min_frontier_cells: 4     # smallest frontier cluster (10 cm cells) worth visiting
min_frontier_distance: 1.0  # m, frontiers closer than this lie in the camera's blind zone
lambda_: 0.0              # unused by FBE
block_stalled_passage: ${protocol.block_stalled_passage}  # as the scorer agents (conf/protocol/)
approach_guard: ${protocol.approach_guard}
stop_at_rejected: ${protocol.stop_at_rejected}
stop_in_view: ${protocol.stop_in_view}
approach_reach: ${protocol.approach_reach}
detection_target: ${protocol.detection_target}
look_around: none         # the authors' FBE never looks around, under every protocol
forward_step: ${sim.forward_step}
turn_deg: ${sim.turn_deg}
seed: 0

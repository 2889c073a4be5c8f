# Frontier-based exploration: nearest frontier cluster on the 2D map, approach on detection.
# The settings every map agent shares: conf/agent/base/map_agent.yaml.
defaults:
  - base/map_agent@_here_
  - _self_

_target_: polo.agents.map_agent.FrontierAgent
name: fbe
replan_every: 20          # steps between goal re-selection
min_frontier_cells: 4     # smallest frontier cluster (10 cm cells) worth visiting
min_frontier_distance: 1.0  # m, frontiers closer than this lie in the camera's blind zone
lambda_: 0.0              # unused by FBE
look_around: none         # the authors' FBE never looks around, under every protocol

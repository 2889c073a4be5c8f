# Max Object Probability: go next to the most probable voxel.
defaults:
  - /scorer@scorer: max_prob
  - _self_

_target_: polo.agents.map_agent.ScorerAgent
name: max_prob
beta: 5.0                 # weight of exploitation (eq. 3); ignored by scorers without it
lambda_: 0.1              # path-cost decay exp(-lambda d_z), 1/m
planner: ${planner}
replan_every: 20          # steps between goal re-selection (K)
field_every: 4            # steps a path field is reused before re-planning on the new map
p_stop: 0.6               # a goal voxel with p >= p_stop counts as found
stop_distance: 0.8        # m, STOP this close to the found goal (success needs <= 1.0)
goal_reached: 0.3         # m, a navigation goal counts as reached
grid_size: 192            # scoring grid cells per side (10 cm)
min_goal_distance: 0.5    # m, candidates closer than this are not goals
switch_margin: 0.2        # keep the current goal unless a candidate scores this much higher
lazy_rescore: 0           # every goal selection is a full scoring
forward_step: ${sim.forward_step}
turn_deg: ${sim.turn_deg}
seed: 0

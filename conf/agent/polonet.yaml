# POLoNet: the U-Net predicts both POLo sums; beta and lambda apply at decision time.
defaults:
  - /scorer@scorer: polonet
  - _self_

_target_: polo.agents.map_agent.ScorerAgent
name: polonet
beta: 5.0                 # weight of exploitation (eq. 3); ignored by scorers without it
lambda_: 0.1              # path-cost decay exp(-lambda d_z), 1/m
planner: ${planner}
replan_every: 30          # steps between full goal re-selections (K); = POLo-R, so the two differ only in the scorer
field_every: 4            # steps a path field is reused before re-planning on the new map
p_stop: 0.6               # a goal voxel with p >= p_stop counts as found
stop_distance: 0.8        # m, STOP this close to the found goal (success needs <= 1.0)
goal_reached: 0.3         # m, a navigation goal counts as reached
grid_size: 192            # scoring grid cells per side (10 cm)
min_goal_distance: 0.5    # m, candidates closer than this are not goals
switch_margin: 0.2        # keep the current goal unless a candidate scores this much higher
lazy_rescore: 16          # as POLo-R: a goal reached between full scorings re-selects among the 16 best cached candidates
forward_step: ${sim.forward_step}
turn_deg: ${sim.turn_deg}
seed: 0

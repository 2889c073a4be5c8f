# @package agent
# What every scorer agent shares: the goal is the best candidate cell of its scorer,
# (explore + beta * exploit) * exp(-lambda_ * path distance). Not an agent on its own: an agent
# YAML takes it as a default and names itself and its scorer, e.g. conf/agent/polo_r.yaml:
#   defaults: [base/scorer_agent@_here_, /scorer@scorer: polo_r, _self_]
#   name: polo_r
# The settings every map agent shares (FBE too): conf/agent/base/map_agent.yaml.
defaults:
  - /agent/base/map_agent@_here_
  - _self_

_target_: polo.agents.map_agent.ScorerAgent
name: ???                 # results and table rows are keyed by it
scorer: ???               # the scorer node (select_candidates, sums, uses_beta)
beta: 5.0                 # weight of exploitation (eq. 3); no effect when scorer.uses_beta is false
lambda_: 0.1              # path-cost decay exp(-lambda d_z), 1/m
replan_every: 30          # steps between full goal re-selections (K); reached goals re-select lazily
grid_size: 192            # scoring grid cells per side (10 cm)
min_goal_distance: 0.5    # m, candidates closer than this are not goals
switch_margin: 0.2        # keep the current goal unless a candidate scores this much higher
lazy_rescore: 16          # a goal reached between full scorings re-scores only the 16 best cached candidates (0 = off)
spent_gain: ${protocol.spent_gain}  # m^2: a reached goal whose visit added less explored area is spent (null = off)
spent_radius: 0.75        # m, candidates this close to a spent goal are not goals
look_around: ${protocol.look_around}  # none | start | goals: a full turn at the start (and on each reached goal)

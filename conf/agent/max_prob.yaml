# Max Object Probability: go next to the most probable voxel.
defaults:
  - base/scorer_agent@_here_
  - /scorer@scorer: max_prob
  - _self_

name: max_prob
replan_every: 20          # steps between goal re-selection (K)
lazy_rescore: 0           # every goal selection is a full scoring

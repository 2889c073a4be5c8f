# POLo-2D: POLo on maps projected to the floor plane.
defaults:
  - base/scorer_agent@_here_
  - /scorer@scorer: polo_2d
  - _self_

name: polo_2d
replan_every: 20          # steps between goal re-selection (K)
lazy_rescore: 0           # every goal selection is a full scoring

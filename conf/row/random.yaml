# @package _global_
# Results-table row: Random (uniformly random actions), DETIC-like perception; a floor for the
# learned baselines (not a row of the paper's table; run it with +row=random).
defaults:
  - override /agent: random
  - override /detector: detic_like
  - _self_

# @package _global_
# Results-table row: POLo-R (150 sampled candidates), beta = 5 (the agents' default), DETIC-like perception.
defaults:
  - override /agent: polo_r
  - override /detector: detic_like
  - _self_

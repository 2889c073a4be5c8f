# @package _global_
# Results-table row: POLo-2D, beta = 5 (the agents' default), DETIC-like perception.
defaults:
  - override /agent: polo_2d
  - override /detector: detic_like
  - _self_

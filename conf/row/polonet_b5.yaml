# @package _global_
# Results-table row: POLoNet, beta = 5 (the agents' default), DETIC-like perception.
defaults:
  - override /agent: polonet
  - override /detector: detic_like
  - _self_

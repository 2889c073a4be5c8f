# @package _global_
# Results-table row: POLoNet, beta = 5 (the agents' default), ground-truth perception.
defaults:
  - override /agent: polonet
  - override /detector: gt
  - _self_

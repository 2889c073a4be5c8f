# @package _global_
# Results-table row: POLo exact on every candidate cell (beyond the paper), beta = 5 (the agents' default).
defaults:
  - override /agent: polo_exact
  - override /detector: detic_like
  - _self_

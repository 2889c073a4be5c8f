# @package _global_
# Stall-ablation arm: protocol v9 for POLo-R: v8, with the wide approach ring (reach) and the probability floor (floor).
defaults:
  - v8
  - reach
  - floor
  - _self_
runner:
  labels:
    arm: v9

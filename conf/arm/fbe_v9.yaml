# @package _global_
# Stall-ablation arm: protocol v9 for FBE: fbe_v8, with the wide approach ring (reach) and the probability floor (floor).
defaults:
  - fbe_v8
  - reach
  - floor
  - _self_
runner:
  labels:
    arm: fbe_v9

# @package _global_
# Stall-ablation arm: protocol v7 for FBE: fbe_v6 with rejected_stop.
defaults:
  - fbe_v6
  - rejected_stop
  - _self_
runner:
  labels:
    arm: fbe_v7

# @package _global_
# Stall-ablation arm: protocol v7 for POLo-R: v6 with rejected_stop.
defaults:
  - v6
  - rejected_stop
  - _self_
runner:
  labels:
    arm: v7

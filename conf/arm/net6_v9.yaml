# @package _global_
# Stall-ablation arm: protocol v9 for POLoNet with the network relabelled under v6: net6_v8 + reach + floor.
defaults:
  - net6_v8
  - reach
  - floor
  - _self_
runner:
  labels:
    arm: net6_v9

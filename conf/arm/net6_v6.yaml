# @package _global_
# Stall-ablation arm: protocol v6 for POLoNet, with the network relabelled under v6: net_v6 + relabelled.
defaults:
  - net_v6
  - relabelled
  - _self_
runner:
  labels:
    arm: net6_v6

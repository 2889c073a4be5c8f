# @package _global_
# Stall-ablation arm: protocol v8 for POLoNet, with the network relabelled under v6: net_v8 + relabelled.
defaults:
  - net_v8
  - relabelled
  - _self_
runner:
  labels:
    arm: net6_v8

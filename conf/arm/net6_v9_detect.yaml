# @package _global_
# Stall-ablation arm: POLoNet (relabelled under v6) under protocol v9 with detection targets (detect).
defaults:
  - net6_v9
  - detect
  - _self_
runner:
  labels:
    arm: net6_v9_detect

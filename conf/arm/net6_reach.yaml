# @package _global_
# Stall-ablation arm: POLoNet (relabelled under v6) under protocol v8 with the one option reach (conf/arm/reach.yaml).
defaults:
  - net6_v8
  - reach
  - _self_
runner:
  labels:
    arm: net6_reach

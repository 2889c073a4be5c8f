# @package _global_
# Stall-ablation arm: POLoNet (relabelled under v6) under protocol v8 with the one option floor (conf/arm/floor.yaml).
defaults:
  - net6_v8
  - floor
  - _self_
runner:
  labels:
    arm: net6_floor

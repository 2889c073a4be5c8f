# @package _global_
# Stall-ablation arm: protocol v8 for POLo-R: v7, judged with success_any.
defaults:
  - v7
  - success_any
  - _self_
runner:
  labels:
    arm: v8

# @package _global_
# Stall-ablation arm: protocol v8 for FBE: fbe_v7, judged with success_any.
defaults:
  - fbe_v7
  - success_any
  - _self_
runner:
  labels:
    arm: fbe_v8

# @package _global_
# Stall-ablation arm: protocol v4 for FBE (which never looks around and has no scorer).
defaults:
  - fbe_v3
  - seen
  - _self_
runner:
  labels:
    arm: fbe_v4

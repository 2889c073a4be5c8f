# @package _global_
# Stall-ablation arm: protocol v6 for FBE: fbe_v3 with pooled planning and fine step checks.
defaults:
  - fbe_v3
  - coarse_fine
  - _self_
runner:
  labels:
    arm: fbe_v6

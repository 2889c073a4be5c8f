# @package _global_
# Stall-ablation arm: protocol v6 for POLoNet: net_v5 with pooled planning and fine step checks.
defaults:
  - net_v5
  - coarse_fine
  - _self_
runner:
  labels:
    arm: net_v6

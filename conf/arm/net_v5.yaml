# @package _global_
# Stall-ablation arm: protocol v5 for POLoNet (whose network keeps its full ray set until it is
# relabelled): nav_hold_guard_fine with spent goals.
defaults:
  - nav_hold_guard_fine
  - spent
  - _self_
runner:
  labels:
    arm: net_v5

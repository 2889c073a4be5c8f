# @package _global_
# Stall-ablation arm: protocol v4 for POLoNet (whose network keeps its full ray set until it is
# relabelled): nav_hold_guard_fine with checked_rule seen_close.
defaults:
  - nav_hold_guard_fine
  - seen
  - _self_
runner:
  labels:
    arm: net_v4

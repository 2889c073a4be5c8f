# @package _global_
# Stall-ablation arm: nav_hold_guard + planning at 5 cm: protocol v3 for POLoNet (whose network
# keeps its full ray set until it is relabelled).
defaults:
  - nav_hold_guard
  - fine
  - _self_
runner:
  labels:
    arm: nav_hold_guard_fine

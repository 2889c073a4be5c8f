# @package _global_
# Stall-ablation arm: passage + look + hold + approach guard: protocol v2 without the camera
# elevations (what protocol=v2 means for POLoNet, whose network keeps its full ray set).
defaults:
  - nav_hold
  - _self_
agent:
  approach_guard: true
runner:
  labels:
    arm: nav_hold_guard

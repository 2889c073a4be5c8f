# @package _global_
# Stall-ablation arm: passage + look + hold + approach guard: protocol v2 without the camera
# elevations (what protocol=v2 means for POLoNet, whose network keeps its full ray set).
agent:
  block_stalled_passage: true
  look_around: goals
  approach_guard: true
mapper:
  checked_for_good: 2.5
  checked_rule: no_far_raise
runner:
  labels:
    arm: nav_hold_guard

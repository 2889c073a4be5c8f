# @package _global_
# Stall-ablation arm: everything of conf/protocol/v2.yaml (nav_hold_elev + approach_guard), set on
# the components so that it sweeps beside the other arms (a test keeps the two equal).
defaults:
  - nav_hold_elev
  - _self_
agent:
  approach_guard: true
runner:
  labels:
    arm: v2

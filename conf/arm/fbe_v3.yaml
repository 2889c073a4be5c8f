# @package _global_
# Stall-ablation arm: protocol v3 for FBE (which never looks around and has no scorer): passage
# blocking, the approach guard, "checked" held and planning at 5 cm; the control beside v3.
defaults:
  - passage
  - hold
  - fine
  - _self_
agent:
  approach_guard: true
runner:
  labels:
    arm: fbe_v3

# @package _global_
# Stall-ablation arm: the two navigation options together (passage + look), the map model as today.
agent:
  block_stalled_passage: true
  look_around: goals
runner:
  labels:
    arm: nav

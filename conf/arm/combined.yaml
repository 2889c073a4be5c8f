# @package _global_
# Stall-ablation arm: passage + look + checked together.
agent:
  block_stalled_passage: true
  look_around: goals
mapper:
  checked_for_good: 2.5
runner:
  labels:
    arm: combined

# @package _global_
# Stall-ablation arm: passage + look + hold (the protocol the noisy-detector arms point to).
agent:
  block_stalled_passage: true
  look_around: goals
mapper:
  checked_for_good: 2.5
  checked_rule: no_far_raise
runner:
  labels:
    arm: nav_hold

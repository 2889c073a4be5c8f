# @package _global_
# Stall-ablation arm: a surface checked from within 2.5 m is no longer raised by farther views
# without a goal detection (checked_rule no_far_raise); close misses and detections count as usual.
mapper:
  checked_for_good: 2.5
  checked_rule: no_far_raise
runner:
  labels:
    arm: hold

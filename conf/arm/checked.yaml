# @package _global_
# Stall-ablation arm: a surface seen within 2.5 m without a goal detection stays checked for good.
mapper:
  checked_for_good: 2.5
runner:
  labels:
    arm: checked

# @package _global_
# Stall-ablation arm for any map agent: a goal detection with no receptacle pixel near it is no
# evidence that frame (mapper.unsupported_goal=ignore) instead of a surface seen without the goal.
# The noisy detector misses a receptacle in some frames; the "X on Y" rule then turned a close,
# confident detection of the goal into a close miss of the voxels it lies in (docs/search.md, the
# seventeenth trace).
mapper:
  unsupported_goal: ignore
runner:
  labels:
    arm: unsupported

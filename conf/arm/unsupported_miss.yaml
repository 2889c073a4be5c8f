# @package _global_
# Stall-ablation arm for any map agent: the unsupported arm (conf/arm/unsupported.yaml) and a miss
# on a voxel that had a goal detection weighs a tenth of the likelihood's close miss
# (mapper.detected_miss_scale=0.1): the noisy detector finds a small goal in about 40% of its
# close views, so a miss is worth about log(0.6) = -0.5, not the -4.6 of a surface seen without
# the goal (docs/search.md, the seventeenth trace).
mapper:
  unsupported_goal: ignore
  detected_miss_scale: 0.1
runner:
  labels:
    arm: unsupported_miss

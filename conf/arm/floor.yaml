# @package _global_
# Stall-ablation arm: the object probability's lower clamp at 1e-4 instead of 1e-6 (mapper.p_min),
# so close misses cannot bury a small object the noisy detector detects only now and then.
mapper:
  p_min: 1.0e-4
runner:
  labels:
    arm: floor

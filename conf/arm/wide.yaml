# @package _global_
# Stall-ablation arm: candidates from a 38.4 m crop around the robot (the whole house) instead of
# 19.2 m.
agent:
  grid_size: 384
runner:
  labels:
    arm: wide

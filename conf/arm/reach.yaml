# @package _global_
# Stall-ablation arm: the approach to a found goal also reaches the cells within 0.9 m of it when
# the ring within 0.72 m is out of reach or its path over 1 m longer (agent.approach_reach).
agent:
  approach_reach: 0.9
runner:
  labels:
    arm: reach

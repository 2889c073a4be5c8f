# @package _global_
# Stall-ablation arm: a full re-scoring every 150 steps (the authors' period) instead of 30.
agent:
  replan_every: 150
runner:
  labels:
    arm: replan

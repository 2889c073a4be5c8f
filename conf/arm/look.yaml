# @package _global_
# Stall-ablation arm: a full turn in place at the start and on reaching each goal.
agent:
  look_around: goals
runner:
  labels:
    arm: look

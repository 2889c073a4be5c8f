# @package _global_
# Stall-ablation arm: today's search protocol (no option set).
runner:
  labels:
    arm: baseline

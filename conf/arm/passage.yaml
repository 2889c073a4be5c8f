# @package _global_
# Stall-ablation arm: the progress watchdog blocks the passage it gave up on, not only the goal.
agent:
  block_stalled_passage: true
runner:
  labels:
    arm: passage

# @package _global_
# Stall-ablation arm: planning on 10 cm cells pooled from the 5 cm clearance, the follower's steps
# checked at 5 cm (planner.fine_clearance), instead of planning at 5 cm (arm fine).
planner:
  resolution: 0.1
  fine_clearance: true
runner:
  labels:
    arm: coarse_fine

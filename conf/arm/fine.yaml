# @package _global_
# Stall-ablation arm: the planner works at the mapper's own 5 cm instead of pooling it to 10 cm
# cells (pooling and inflation leave a narrow passage one cell wide, and no 30-degree heading's
# step stays on it: the follower paces in front of a passage it planned through).
planner:
  resolution: 0.05
runner:
  labels:
    arm: fine

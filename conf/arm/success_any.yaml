# @package _global_
# Stall-ablation arm: a STOP succeeds in every cell within reach that sees the goal
# (sim.success_cells=any), not only in cells whose centre is navigable.
sim:
  success_cells: any
runner:
  labels:
    arm: success_any

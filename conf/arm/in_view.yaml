# @package _global_
# Stall-ablation arm: STOP only where the map has the found voxel in view (agent.stop_in_view).
agent:
  stop_in_view: true
runner:
  labels:
    arm: in_view

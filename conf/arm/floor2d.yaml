# @package _global_
# Stall-ablation arm (agent=polo_2d; no other agent reads it): the floor's own layer no longer
# makes a 2D column occupied, so POLo-2D's rays cross the explored floor
# (protocol.polo2d_floor_is_obstacle=false; docs/search.md).
protocol:
  polo2d_floor_is_obstacle: false
runner:
  labels:
    arm: floor2d

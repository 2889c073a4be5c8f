# @package _global_
# Stall-ablation arm (agent=polo_2d; no other agent reads it): a 2D column's probability is the
# maximum over the voxels an object can rest on, not over the whole column, so the vertical faces
# of a shelf that far views raised as receptacle no longer keep its column promising
# (protocol.polo2d_column_prob=support; docs/search.md).
protocol:
  polo2d_column_prob: support
runner:
  labels:
    arm: support2d

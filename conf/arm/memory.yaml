# @package _global_
# Stall-ablation arm for any map agent: the confirm arm (conf/arm/confirm.yaml, = protocol v12 on
# top of v11), and a goal pixel with no receptacle pixel near it in its frame is still supported
# when a voxel an earlier frame detected as receptacle lies within 0.15 m below / around its hit
# voxel (mapper.support_memory=0.15): the nineteenth trace (docs/search.md), where the noisy
# detector labels a close cabinet as something else in half the frames (its confusion persists),
# and the goal detections of exactly those frames were dropped.
defaults:
  - confirm
  - _self_
mapper:
  support_memory: 0.15
runner:
  labels:
    arm: memory

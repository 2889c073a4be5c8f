# @package _global_
# Stall-ablation arm for any map agent: the memory arm (conf/arm/memory.yaml), where a voxel
# supports a goal pixel from memory only when two frames at least, and a third at least of the
# frames that hit it, detected it as receptacle (mapper.support_memory_frames=2,
# mapper.support_memory_share=0.34): the memory arm's wrong STOPs (docs/search.md, the nineteenth
# trace) were distractors on another surface that a single frame had mislabelled as the
# receptacle (a cabinet called "shelf" once).
defaults:
  - memory
  - _self_
mapper:
  support_memory_share: 0.34
  support_memory_frames: 2
runner:
  labels:
    arm: memory_share

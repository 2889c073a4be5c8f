# @package _global_
# Stall-ablation arm: the two navigation options together (passage + look), the map model as today.
defaults:
  - passage
  - look
  - _self_
runner:
  labels:
    arm: nav

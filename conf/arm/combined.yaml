# @package _global_
# Stall-ablation arm: passage + look + checked together.
defaults:
  - nav
  - checked
  - _self_
runner:
  labels:
    arm: combined

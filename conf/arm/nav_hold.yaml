# @package _global_
# Stall-ablation arm: passage + look + hold (the protocol the noisy-detector arms point to).
defaults:
  - nav
  - hold
  - _self_
runner:
  labels:
    arm: nav_hold

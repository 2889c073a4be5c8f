# @package _global_
# Stall-ablation arm: protocol v7 for POLoNet (the v1-labelled network): net_v6 with rejected_stop.
defaults:
  - net_v6
  - rejected_stop
  - _self_
runner:
  labels:
    arm: net_v7

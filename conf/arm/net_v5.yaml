# @package _global_
# Stall-ablation arm: protocol v5 for POLoNet (whose network keeps its full ray set until it is
# relabelled): net_v4 with spent goals.
defaults:
  - net_v4
  - spent
  - _self_
runner:
  labels:
    arm: net_v5

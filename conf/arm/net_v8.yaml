# @package _global_
# Stall-ablation arm: protocol v8 for POLoNet (the v1-labelled network): net_v7, judged with success_any.
defaults:
  - net_v7
  - success_any
  - _self_
runner:
  labels:
    arm: net_v8

# @package _global_
# Stall-ablation arm for any scorer agent: the path-cost decay at 0.01 /m (conf/arm/lambda2d.yaml,
# which measured it on POLo-2D first), labelled lambda001.
defaults:
  - lambda2d
  - _self_
runner:
  labels:
    arm: lambda001

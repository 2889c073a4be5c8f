# @package _global_
# Stall-ablation arm: everything of conf/protocol/v6.yaml (v5 with pooled planning and fine step
# checks), set on the components so that it sweeps beside the other arms.
defaults:
  - v5
  - coarse_fine
  - _self_
runner:
  labels:
    arm: v6

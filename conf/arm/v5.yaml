# @package _global_
# Stall-ablation arm: everything of conf/protocol/v5.yaml (v3 with spent goals), set on the
# components so that it sweeps beside the other arms (a test keeps the two equal).
defaults:
  - v3
  - spent
  - _self_
runner:
  labels:
    arm: v5

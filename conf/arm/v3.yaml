# @package _global_
# Stall-ablation arm: everything of conf/protocol/v3.yaml (v2 + planning at 5 cm), set on the
# components so that it sweeps beside the other arms (a test keeps the two equal).
defaults:
  - v2
  - fine
  - _self_
runner:
  labels:
    arm: v3

# @package _global_
# Stall-ablation arm: everything of conf/protocol/v4.yaml (v3 with checked_rule seen_close), set on
# the components so that it sweeps beside the other arms (a test keeps the two equal).
defaults:
  - v3
  - seen
  - _self_
runner:
  labels:
    arm: v4

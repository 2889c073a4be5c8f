# @package _global_
# Stall-ablation arm: everything of conf/protocol/v2.yaml (nav_hold_elev + approach_guard), set on
# the components so that it sweeps beside the other arms (a test keeps the two files equal).
agent:
  block_stalled_passage: true
  look_around: goals
  approach_guard: true
  scorer:
    elevation_deg: [-57.1, -2.9]
mapper:
  checked_for_good: 2.5
  checked_rule: no_far_raise
runner:
  labels:
    arm: v2

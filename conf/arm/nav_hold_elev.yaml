# @package _global_
# Stall-ablation arm: passage + look + hold + the camera's elevations in the score (scorers with a
# ray set: polo, polo_r, polo_exact; POLoNet needs labels scored that way first).
agent:
  block_stalled_passage: true
  look_around: goals
  scorer:
    elevation_deg: [-57.1, -2.9]
mapper:
  checked_for_good: 2.5
  checked_rule: no_far_raise
runner:
  labels:
    arm: nav_hold_elev

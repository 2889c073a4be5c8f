# @package _global_
# Stall-ablation arm: passage + look + hold + the camera's elevations in the score (scorers with a
# ray set: polo, polo_r, polo_exact; POLoNet needs labels scored that way first).
defaults:
  - nav_hold
  - elevation
  - _self_
runner:
  labels:
    arm: nav_hold_elev

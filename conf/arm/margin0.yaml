# @package _global_
# Stall-ablation arm for any map agent: the planner plans on cells whose clearance is the robot's
# radius alone (planner.inflation_margin=0.0, 0.03 in every protocol), the clearance its follower
# already checks each step with. With the margin, a passage the robot fits through with 20 cm to
# spare (a bedroom's bed corner and a shelf) had no connected planning cell, the only route to the
# room behind it went through an unobserved wall, and the room was never entered
# (docs/search.md, the eighteenth trace).
planner:
  inflation_margin: 0.0
runner:
  labels:
    arm: margin0

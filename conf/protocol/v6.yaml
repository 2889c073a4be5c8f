# The search protocol v6: everything of v5 (conf/protocol/v5.yaml), with v3's fix of narrow passages
# at a quarter of its FMM cost: the planner inflates obstacles at the map's 5 cm, plans (FMM) on
# the 10 cm cells any of whose 5 cm cells is clear, and the follower checks its steps on the 5 cm
# cells where the robot's disc clears every obstacle (planner.fine_clearance). POLoNet is the network
# relabelled and retrained under v6 (polo/assets/polonet/README.md).
defaults:
  - v5
  - _self_
planner_resolution: 0.1
fine_clearance: true
polonet_checkpoint: polonet_protocol_v6.pt

# The search protocol v7: everything of v6 (conf/protocol/v6.yaml), and a found goal whose
# approach was given up still ends the episode when the robot comes within stop_distance of it
# (agent.stop_at_rejected). Under v6 POLo-R found a bowl on a counter at step 75 (p 0.999), gave
# its approach up at step ~250 and then walked past it at 0.6 m for 900 steps (docs/search.md).
defaults:
  - v6
  - _self_
stop_at_rejected: true

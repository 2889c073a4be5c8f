# The search protocol v10: v9 (conf/protocol/v9.yaml), and POLo-2D's floor-plane projection no
# longer counts the floor's own layer as an obstacle (agent.scorer.floor_is_obstacle=false). Under
# v9 every floor column the depth camera had seen was occupied in POLo-2D's 2D map, so its 2D rays
# stopped at once inside the explored area and its exploration sums collapsed to ~0 there
# (docs/search.md, the thirteenth trace). Only POLo-2D reads the key: every other agent's config
# is the same under v9 and v10.
defaults:
  - v9
  - _self_

polo2d_floor_is_obstacle: false

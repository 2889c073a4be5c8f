# The search protocol v8: the agents of v7 (conf/protocol/v7.yaml), judged by where they stop:
# a STOP within 1 m of the goal that sees it succeeds in every cell, also one whose centre the
# robot's disc could not take (sim.success_cells=any). Under v6 with the gt detector, 4 of the 6
# wrong STOPs of POLo-R looked into were 0.64-0.78 m from the goal in clear view, at the edge of the
# free space, in a 5 cm cell whose centre is not navigable (docs/search.md). The episodes, their
# shortest paths and the agents are those of v7.
defaults:
  - v7
  - _self_
success_cells: any

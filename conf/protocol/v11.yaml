# The search protocol v11: v10 (conf/protocol/v10.yaml), and a column of POLo-2D's 2D map takes its
# probability from the voxels an object can rest on (agent.scorer.column_prob=support), not from
# the whole column. Under v10 the vertical faces of a shelf, raised as receptacle by views from
# 1.5-2.5 m that a close look never lowers, kept its column at p = 0.5 through every visit and the
# robot circled the first rooms' shelves (docs/search.md, the fourteenth trace). Only POLo-2D reads
# the key: every other agent's config is the same under v10 and v11.
defaults:
  - v10
  - _self_

polo2d_column_prob: support

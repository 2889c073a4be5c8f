# The search protocol v5: everything of v4 (conf/protocol/v4.yaml), and a scorer agent's goal whose
# visit (the walk there and the look around) added less than 0.5 m^2 of explored area is spent:
# cells within 0.75 m of it are not goals from then on. Under v4 POLoNet kept choosing cells
# 0.5 m apart at which it predicted an exploration sum of 17-19 and each visit observed nothing
# (docs/search.md).
defaults:
  - v4
  - _self_
spent_gain: 0.5

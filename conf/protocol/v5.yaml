# The search protocol v5: everything of v3 (conf/protocol/v3.yaml; not v4's seen_close, which
# traded trapped stalls for goals the noisy detector missed from 1.5-2.5 m), and a scorer agent's
# goal whose visit (the walk there and the look around) added less than 0.5 m^2 of explored area
# is spent: cells within 0.75 m of it are not goals from then on. Under v3 POLoNet kept choosing
# cells 0.5 m apart at which it predicted an exploration sum of 17-19 and each visit observed
# nothing (docs/search.md).
defaults:
  - v3
  - _self_
spent_gain: 0.5

# POLoNet: the U-Net predicts both POLo sums; beta and lambda apply at decision time.
# Same agent settings as POLo-R (conf/agent/base/scorer_agent.yaml), so the two differ only in the scorer.
defaults:
  - base/scorer_agent@_here_
  - /scorer@scorer: polonet
  - _self_

name: polonet

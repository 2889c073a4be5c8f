# POLo-R (paper): exact POLo on 150 uniformly sampled candidates.
# Agent settings: conf/agent/base/scorer_agent.yaml (shared by every scorer agent).
defaults:
  - base/scorer_agent@_here_
  - /scorer@scorer: polo_r
  - _self_

name: polo_r

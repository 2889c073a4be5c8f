# POLo exact on every reachable candidate cell (beyond the paper).
defaults:
  - base/scorer_agent@_here_
  - /scorer@scorer: polo
  - _self_

name: polo_exact
replan_every: 40          # steps between goal re-selection (K)

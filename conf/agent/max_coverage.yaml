# Max Coverage (next-best-view): most visible unknown voxels, path-decayed.
defaults:
  - base/scorer_agent@_here_
  - /scorer@scorer: gain
  - _self_

name: max_coverage

# The search protocol v4: everything of v3 (conf/protocol/v3.yaml), and a surface that never showed
# the goal is checked when seen from within 2.5 m (checked_rule seen_close: at most the prior, far
# views no longer raise it; a goal detection un-checks it for good). Under v3 a shelf seen from
# 1.5-2.5 m was raised by every frame (the likelihood's close look is within 1.43 m) and the robot
# kept viewing it from there (docs/search.md).
defaults:
  - v3
  - _self_
checked_rule: seen_close

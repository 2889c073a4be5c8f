# @package _global_
# Stall-ablation arm: checked_rule seen_close: a surface that never showed the goal and is seen
# from within 2.5 m is checked (at most the prior, far views no longer raise it); a goal detection
# un-checks it for good. Ends the loop of a robot viewing a shelf from 1.5-2.5 m, where every frame
# raised it and none lowered it.
mapper:
  checked_for_good: 2.5
  checked_rule: seen_close
runner:
  labels:
    arm: seen

# @package _global_
# Stall-ablation arm for any map agent: the confirm arm (conf/arm/confirm.yaml, = protocol v12 on
# top of v11), and a receptacle voxel that never had a goal detection is checked after 8 looks
# from within checked_for_good (2.5 m) that raised it (mapper.far_checks=8): the twentieth trace
# (docs/search.md), where the low levels of a shoe shelf, hidden from close by the level above,
# were raised by every look from 1.5-2.5 m and held POLo-R in front of the shelf for 800 steps.
defaults:
  - confirm
  - _self_
mapper:
  far_checks: 8
runner:
  labels:
    arm: farcheck

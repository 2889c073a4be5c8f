# @package _global_
# Stall-ablation arm for any map agent: cells that clear the robot's radius but not its 3 cm
# inflation margin are plannable at a quarter of the speed (planner.tight_speed=0.25; null, a hard
# margin, in every protocol): a passage the robot fits through with less than the margin to spare
# keeps a connected planning route, while paths keep the margin wherever it costs little detour
# (docs/search.md, the eighteenth trace; margin0 drops the margin altogether).
planner:
  tight_speed: 0.25
runner:
  labels:
    arm: tight

# @package _global_
# Stall-ablation arm for any map agent: the approach to a found goal plans only to the ring cells
# the map has explored (agent.approach_sources=explored), where there are any. A goal on a counter
# against a wall has ring cells behind the wall; unknown, they count as free, and the approach
# walked round the outside of the house looking for a way to them (docs/search.md, the sixteenth
# trace).
agent:
  approach_sources: explored
runner:
  labels:
    arm: sources

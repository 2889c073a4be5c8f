# The search protocol v3: everything of v2 (conf/protocol/v2.yaml), and the planner works at the
# mapper's own 5 cm. Pooled to 10 cm cells and inflated by the robot's radius, a passage 0.5-0.6 m
# wide keeps one free cell, no 30-degree heading's 0.25 m step stays on it, and the robot paces
# in front of a passage it planned through (docs/search.md). POLoNet keeps every elevation until
# it is relabelled.
defaults:
  - v2
  - _self_
planner_resolution: 0.05

# @package _global_
# Stall-ablation arm: a scorer agent's goal whose visit added less than 0.5 m^2 of explored area is
# spent (cells within agent.spent_radius of it are not goals from then on).
agent:
  spent_gain: 0.5
runner:
  labels:
    arm: spent

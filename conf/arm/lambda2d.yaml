# @package _global_
# Stall-ablation arm (run with agent=polo_2d): the path-cost decay exp(-lambda d) at 0.01 /m
# instead of 0.1, so a candidate that sees into unexplored rooms from a doorway 6 m away is not
# cut below the candidates next to the robot, whose exploration sums the same far rooms make
# flat (docs/search.md, the fifteenth trace). 0.011 is the val-tuned POLoNet row's decay.
agent:
  lambda_: 0.01
runner:
  labels:
    arm: lambda2d

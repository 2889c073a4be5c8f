# @package _global_
# Stall-ablation arm: a frame whose detector scores at least 3 goal pixels next to the receptacle
# at 0.85 or more makes their 3D median a found goal (agent.detection_target), also where the
# map's probability has not reached p_stop.
agent:
  detection_target: 0.85
runner:
  labels:
    arm: detect

# @package _global_
# Stall-ablation arm: STOP near a found goal also after its approach was given up
# (agent.stop_at_rejected).
agent:
  stop_at_rejected: true
runner:
  labels:
    arm: rejected_stop

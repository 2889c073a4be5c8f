# @package _global_
# Stall-ablation arm: POLoNet with the network relabelled and retrained under protocol v6
# (polo/assets/polonet/polonet_protocol_v6.pt: POLo's rays over the camera's elevations, checked
# surfaces that far views no longer raise) instead of the one labelled under v1.
agent:
  scorer:
    checkpoint: polonet_protocol_v6.pt
runner:
  labels:
    arm: relabelled

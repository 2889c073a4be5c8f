# @package _global_
# Stall-ablation arm: POLo's rays only over the camera's elevations (30 deg tilt, 54 deg vertical
# field of view); for scorers with a ray set (polo, polo_r, polo_exact, gain) only.
agent:
  scorer:
    elevation_deg: [-57.1, -2.9]
runner:
  labels:
    arm: elevation

# The search protocol v9: the agents of v8 (conf/protocol/v8.yaml), and the approach to a found goal
# also reaches the cells within 0.9 m of it (agent.approach_reach) when the ring within 0.72 m is out
# of reach or its path is over 1 m longer. Under v8 POLoNet found a cup on a 0.62 m deep counter
# against a wall at step 37 (p 0.96); the robot's nearest free cell is 0.70 m from it, the approach
# wandered for 113 steps, gave the cup up, and the episode timed out with the cup found
# (docs/search.md). The success distance is 1.0 m from the goal's centre; 0.9 leaves the found
# voxel's offset from that centre.
defaults:
  - v8
  - _self_
approach_reach: 0.9
# and the object probability's lower clamp is 1e-4 (mapper.p_min; 1e-6 before): the detector fires
# on a small object in 2 of 18 close views, each close miss divides the odds by 100 and one close
# detection multiplies them by about 400, so at 1e-6 a toy on a bed seen 25 times from close and
# detected 5 times never reached p_stop; at 1e-4 two detections find it (docs/search.md).
p_min: 1.0e-4

# The search protocol v12, the default (experiment=paper_table names v11, the protocol of the
# committed Table II, until its v12 re-run in docs/results/test200_v12 is whole): v11 (conf/protocol/v11.yaml), and a goal detection outlives the frames that miss it while
# a STOP waits for a frame that detects the goal at the target. A goal detection with no
# receptacle pixel near it is no evidence (mapper.unsupported_goal=ignore), a miss on a voxel
# that had a goal detection weighs a tenth of a surface's close miss
# (mapper.detected_miss_scale=0.1: the noisy detector finds a small goal in about 40% of its
# close views), and within reach of a found goal the agent STOPs only on a frame whose detector
# scores a goal pixel within 0.3 m of it, setting the target aside after 8 frames without one
# (agent.confirm_stop=8). docs/search.md: the seventeenth trace and the confirm arm (200 paired
# val episodes, noisy detector: POLo-R 75.5 -> 80.5%, p 0.041; POLoNet 76 -> 81%, p 0.031).
# Every map agent reads the keys (FBE too); no exact POLo label changes.
defaults:
  - v11
  - _self_

unsupported_goal: ignore
detected_miss_scale: 0.1
confirm_stop: 8

# @package _global_
# Stall-ablation arm for any map agent: within reach of a found goal, STOP only on a frame whose
# detector scores a goal pixel within 0.3 m of it (agent.confirm_stop=8 frames, turning to face
# it; then set it aside for 150 steps), and a miss on a voxel that had a goal detection weighs a
# tenth of a surface's close miss (mapper.detected_miss_scale=0.1), with mapper.unsupported_goal
# =ignore: the seventeenth trace's unsupported_miss arm, whose slower fade kept false detections
# long enough for wrong STOPs, with the STOP check it lacked (docs/search.md).
mapper:
  unsupported_goal: ignore
  detected_miss_scale: 0.1
agent:
  confirm_stop: 8
runner:
  labels:
    arm: confirm

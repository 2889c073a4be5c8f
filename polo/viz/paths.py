"""Entity paths of a POLo recording, in one place.

The recorder logs to these paths and the default blueprint lays them out; tests and notebooks
that read recordings back import them from here. Everything under ``world/`` is in the world frame
(x east, y north, z up, metres), except what hangs below ``ROBOT_BASE``, which moves with the robot.
"""

from __future__ import annotations

WORLD = "world"

# static house geometry (logged once per episode with static=True)
HOUSE = "world/house"
HOUSE_FLOOR = "world/house/floor"  # one flat slab per room, labelled with the room type
HOUSE_WALLS = "world/house/walls"
HOUSE_RECEPTACLES = "world/house/receptacles"  # coloured by category
HOUSE_CLUTTER = "world/house/clutter"
HOUSE_OBJECTS = "world/house/objects"  # small target-like objects, bright and labelled
HOUSE_GOAL_INSTANCES = "world/house/goal_instances"  # the episode's goal objects, highlighted
HOUSE_SUCCESS_REGION = "world/house/success_region"  # floor cells where STOP succeeds
HOUSE_PROMISING = "world/house/promising_surfaces"  # top surfaces of the receptacle category

# robot: `ROBOT` is only a group, so that the trajectory (world coordinates) does not inherit the
# pose transform that `ROBOT_BASE` carries
ROBOT = "world/robot"
ROBOT_BASE = "world/robot/base"  # Transform3D per step + static body and heading arrow
ROBOT_CAMERA = "world/robot/base/camera"  # static mount transform + pinhole frustum
TRAJECTORY = "world/robot/trajectory"  # growing LineStrips3D of visited positions

# agent state
MAP_VOXELS = "world/map/voxels"  # occupied voxels coloured by object probability
MAP_SCORE = "world/map/score"  # current score map (e.g. POLo) as a heat map over the floor
GOAL = "world/goal"  # the goal position the agent chose
PLAN = "world/plan"  # the planned path to it

# camera images
CAMERA = "camera"
CAMERA_DEPTH = "camera/depth"
CAMERA_RGB = "camera/rgb"
DETECTIONS = "camera/detections"
DETECTIONS_GOAL = "camera/detections/goal"  # s_goal per pixel
DETECTIONS_RECEPTACLE = "camera/detections/receptacle"  # s_recp per pixel

# scalars and text
METRICS = "metrics"  # metrics/<key>: per-step metrics passed to log_step
RESULT = "result"  # result/<key>: final episode metrics, logged at the last step
EVENTS = "events"  # text log: agent mode changes, collisions, STOP
SUMMARY = "summary"  # static markdown table of the episode result


def metric(key: str) -> str:
    """Entity path of a per-step metric."""
    return f"{METRICS}/{key}"


def result(key: str) -> str:
    """Entity path of a final episode metric."""
    return f"{RESULT}/{key}"

"""``sim=mujoco_house``: procedural houses in MuJoCo, sensed by a depth + instance-id camera.

One module per concern:

* :mod:`polo.sim.house`: :class:`~polo.sim.house.HouseParams` and ``generate_house``, the public
  entry point for houses, built from
  :mod:`~polo.sim.catalogue` (categories, sizes, priors, colours),
  :mod:`~polo.sim.layout` (rooms, doors, walls), :mod:`~polo.sim.furniture` (receptacles and
  clutter), :mod:`~polo.sim.objects` (small objects on receptacles) and
  :mod:`~polo.sim.mjcf` (instances, geoms and the MJCF text).
* :mod:`polo.sim.world`: the compiled MuJoCo model and the robot-disc collision rule;
  :mod:`polo.sim.truth`: navigability, geodesic distance, line of sight, episode ground truth;
  :mod:`polo.sim.store`: the cache of compiled houses with their navigability grids.
* :mod:`polo.sim.cameras`: the OpenGL and ray-cast depth + instance-id cameras.
* :mod:`polo.sim.episodes`: the episode splits (:class:`~polo.sim.episodes.EpisodeDataset`).
* :mod:`polo.sim.mujoco_sim`: the simulator itself (reset / step / observe).

MuJoCo refuses to import at all with an unknown ``MUJOCO_GL``, which would also break the GL-free
raycast backend. So this package, before any of its modules imports ``mujoco``, defaults
``MUJOCO_GL`` to ``egl`` and replaces an unknown value by ``disable``; :data:`BAD_MUJOCO_GL` keeps
the unknown value so that a GL camera (``sim.backend=egl``) can name it.
"""

from __future__ import annotations

import logging
import os

os.environ.setdefault("MUJOCO_GL", "egl")
# PyOpenGL announces at INFO, in every run, that its optional accelerator module is missing
logging.getLogger("OpenGL.acceleratesupport").setLevel(logging.WARNING)
VALID_MUJOCO_GL = ("egl", "osmesa", "glx", "glfw", "enable", "enabled", "on", "true", "1", "",
                   "disable", "disabled", "off", "false", "0")
BAD_MUJOCO_GL = (os.environ["MUJOCO_GL"]
                 if os.environ["MUJOCO_GL"].lower().strip() not in VALID_MUJOCO_GL else None)
if BAD_MUJOCO_GL is not None:
    os.environ["MUJOCO_GL"] = "disable"

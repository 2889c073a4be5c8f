# POLo exact (paper eq. 3) on the 10 cm scoring grid: every candidate the agent passes is scored.
_target_: polo.scoring.PoloScorer
# visible voxels with p >= delta form the exploitation sum (weighted by beta), the rest the
# exploration sum. 0.05 is 50x the mapper's unknown prior p0 (0.001) and far above checked
# surfaces (~1e-5), below receptacle surfaces seen from beyond mapper.likelihood.close_distance
# (rising with every such frame up to mapper.no_goal_cap = 0.5) and goal detections:
# exploitation = "promising, not yet checked" (docs/results/beta_sensitivity.md).
delta: 0.05
range_m: ${sim.camera.max_depth}  # horizontal ray range, m (the depth camera's range)
camera_height: ${sim.camera.mount_height}  # camera height above the floor, m
n_azimuth: 640        # azimuths (multiple of 4): rays 1 voxel apart at 10 m
n_elevation: 64       # elevation rays per azimuth (<= 64), spacing ~1 voxel at each ray's far end
num_candidates: null  # null = score every candidate passed (POLo exact)
backend: numba        # numba (CPU kernel) | torch (vectorised, any torch device)
device: cpu           # torch device, only for backend=torch
elevation_deg: ${protocol.elevation_deg}   # null: rays over every elevation (a panoramic camera) | [lowest, highest] degrees,
                      # e.g. [-57.1, -2.9]: the robot camera's (30 deg tilt, 54 deg vertical FOV)
torch_chunk: 4        # candidates per torch batch (~40 MB of temporaries each at 640 x 64 rays)

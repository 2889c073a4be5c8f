# Max Coverage (next-best-view): Gain(z) = number of visible unknown voxels * exp(-lambda d_z).
# Same visibility (ray set, kernel) as POLo; beta is ignored.
_target_: polo.scoring.GainScorer
range_m: ${sim.camera.max_depth}  # horizontal ray range, m (the depth camera's range)
camera_height: ${sim.camera.mount_height}  # camera height above the floor, m
n_azimuth: 640        # azimuths (multiple of 4)
n_elevation: 64       # elevation rays per azimuth (<= 64)
num_candidates: 150   # sampled uniformly like POLo-R (null = every candidate passed)
elevation_deg: ${protocol.elevation_deg}   # as scorer=polo: null = every elevation | [lowest, highest] degrees
backend: numba        # numba | torch
device: cpu           # torch device, only for backend=torch
torch_chunk: 4        # candidates per torch batch

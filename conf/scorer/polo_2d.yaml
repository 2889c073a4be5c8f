# POLo-2D: eq. 3 on the floor-plane projection (column occupied if any voxel is, unknown if all
# are; probability = max over the column) with a 2D panoramic ray cast. A table blocks like a wall.
_target_: polo.scoring.Polo2DScorer
delta: 0.05           # exploitation threshold on the column probability (see polo.yaml)
range_m: ${sim.camera.max_depth}  # horizontal ray range, m (the depth camera's range)
n_azimuth: 640        # azimuths (multiple of 4)
num_candidates: 150   # sampled uniformly like POLo-R (null = every candidate passed)
backend: numba        # numba | torch
device: cpu           # torch device, only for backend=torch
torch_chunk: 16       # candidates per torch batch
floor_is_obstacle: ${protocol.polo2d_floor_is_obstacle}  # true: a seen floor blocks the 2D rays (the committed rows); false: only what stands on it
column_prob: ${protocol.polo2d_column_prob}  # max: over the column (the paper); support: over the voxels an object can rest on

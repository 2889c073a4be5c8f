# One rerun recording per episode: <run dir>/recordings/<episode_id>.rrd (open: rerun <file>.rrd).
# See docs/recordings.md for what a recording shows. Cost at the defaults (benchmarks/recording.py,
# 120x160 camera): 1-2 ms CPU per step, 25-40 MB per 1000 steps; shrink with the knobs below.
_target_: polo.viz.rerun_recorder.RerunRecorder
output_dir: ${hydra:runtime.output_dir}  # run dir; files go to <output_dir>/recordings/
episodes: null          # record at most this many episodes of the run (null = all of them)
image_every: 1          # log camera images (depth / RGB / detections) every N steps
log_depth: true         # depth image (uint16 millimetres)
log_rgb: true           # RGB image, when the simulator renders one
rgb_jpeg_quality: 90    # JPEG quality for RGB (null = raw pixels, lossless, ~10x larger)
log_detections: true    # detector score images s_goal / s_recp
voxels_every: 10        # occupied voxels coloured by object probability every N steps (0 = never)
max_voxels: 50000       # at most this many voxels per snapshot
voxel_size: 0.05        # m, drawn voxel size (the mapper's voxel_size wins when it has one)
score_map_every: 1      # score map heat map at most every N steps, only when it changed (0 = never)
max_score_points: 40000 # subsample the score map to at most this many floor points
log_camera: true        # camera frustum on the robot
camera: ${sim.camera}   # the camera it records: frustum pose and focal length, depth colour range
robot_radius: ${sim.robot_radius}  # m, drawn robot body
robot_height: ${sim.robot_height}  # m, drawn robot body
flush_every: 100        # poses and per-step metrics are sent in batches of N steps
strict: false           # true: a logging failure raises instead of warning + counting

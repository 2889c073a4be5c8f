# The search protocol the stall ablation points to (docs/search.md, docs/results/stall_ablation):
# the watchdog blocks the gap it gave up on, scorer agents turn a full circle at the start and on
# each reached goal, a surface checked from within 2.5 m is no longer raised by far views (close
# misses and goal detections still count: robust to a noisy detector's misses), and POLo's rays
# span only the camera's elevations (30 deg tilt, 54 deg vertical field of view). POLoNet keeps
# the network labelled under v1 (every elevation); v6 ships one labelled under v6.
block_stalled_passage: true
look_around: goals
approach_guard: true
stop_at_rejected: false
stop_in_view: false
approach_reach: null
detection_target: null
approach_sources: any
confirm_stop: null
p_min: 1.0e-6
success_cells: navigable
checked_for_good: 2.5
checked_rule: no_far_raise
unsupported_goal: checked
detected_miss_scale: 1.0
support_memory: 0.0
elevation_deg: [-57.1, -2.9]
polo2d_floor_is_obstacle: true # as v1 (the committed POLo-2D rows); conf/arm/floor2d.yaml ablates it
polo2d_column_prob: max        # as v1; conf/arm/support2d.yaml ablates it
planner_resolution: 0.1
spent_gain: null
fine_clearance: false
planner_tight_speed: null
polonet_checkpoint: null   # the shipped polonet.pt: labelled under v1 (every elevation); v6 has its own

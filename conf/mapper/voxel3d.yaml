# Global 3D occupancy + object-probability voxel maps, centred on the start pose.
_target_: polo.mapping.voxel_map.Voxel3DMapper
voxel_size: 0.05          # m; arrays are [z, y, x]
extent_x: 40.0            # m, grid width (holds a 20 m house from any start pose)
extent_y: 40.0            # m
height: 1.5               # m above the floor -> 30 layers
max_range: null           # planar range (m) beyond which returns only carve free; null = camera max_depth
# occupancy (log-odds, OctoMap-style inverse sensor model)
p_hit: 0.7                # per-frame update of the voxel a ray ends in
p_miss: 0.4               # per-frame update of voxels a ray passes through
p_occ_min: 0.12           # clamping
p_occ_max: 0.97
occupied_threshold: 0.5   # occupied if p > this
free_threshold: 0.5       # free if p < this (in between / never observed: unknown)
# object probability M^p, paper eq. (2): l_t = l_{t-1} + logit(p(v|o_t)) - logit(p0), clamped
# p0 is small so that a promising surface (p >= scorer.delta) outweighs many unknown voxels: with
# p0 = 0.1 the exploration sum was ~80x the exploitation sum and beta 1..5 changed no decision
# (docs/results/beta_sensitivity.md); "checked" likelihoods below must stay under p0.
p0: 0.001                 # prior of an unobserved voxel
p_min: ${protocol.p_min}  # clamping (1e-6 to v8; v9: 1e-4, so a close detection of a small object the
                          # detector kept missing can still raise it: docs/search.md)
p_max: 0.999
no_goal_cap: 0.5          # evidence without a goal detection never raises p above this (1.0 = pure eq. 2)
goal_evidence: 0.5        # goal score from which evidence counts as a goal detection for the cap
# derived 2D views
robot_height: ${sim.robot_height}  # obstacles: occupied voxels in layers starting in [obstacle_min_height, robot_height)
obstacle_min_height: 0.1
floor_tolerance: 0.025    # returns up to this far below z=0 count as floor (layer 0)
# speed: coarse-to-fine carving near the camera (0 = every ray carves from the camera, exact)
carve_levels: 3
carve_spacing: 0.7        # voxels; ray spacing up to which coarser rays alone carve (99.95% same states as exact)
checked_for_good: ${protocol.checked_for_good}  # m: a surface seen this close without a goal detection stays at p_min for good
                        # (null: today's model, where farther frames can raise it again)
checked_rule: ${protocol.checked_rule}     # floor: a checked voxel stays at p_min (a goal detection un-checks it);
                        # no_far_raise: only evidence that would raise it without a goal detection is
                        # refused, close misses and detections count as unchecked (robust to detector misses);
                        # seen_close: a voxel that never had a goal detection is checked when seen this close
                        # (at most the prior, far views no longer raise it); a goal detection un-checks it for good
goal_support_px: 3        # "X on Y": goal pixels count only within this many pixels of a receptacle pixel (0 = off)
detected_miss_scale: ${protocol.detected_miss_scale}  # (0, 1]: the weight of a miss on a voxel that had a goal detection
support_memory: ${protocol.support_memory}  # m, 0 = off: a goal pixel without a receptacle pixel near it is still supported
                        # by a voxel an earlier frame detected as receptacle within this far below / around its voxel
support_memory_share: 0.0  # [0, 1): ... in at least this share of the frames that hit it
support_memory_frames: 1   # ... and in at least this many frames
far_checks: null          # checked_rule no_far_raise: this many raising looks from within checked_for_good (1.4-2.5 m)
                          # without a goal detection check a voxel too (at most the prior; null = off, only a lowering look checks)
unsupported_goal: ${protocol.unsupported_goal}  # checked: a goal pixel without a receptacle pixel near is a surface seen without
                        # the goal; ignore: no evidence this frame (the frame missed the receptacle, not the goal)
likelihood:
  # p(v | o_t) = g(s_goal, s_recp, d)
  _target_: polo.mapping.likelihood.DistanceWeightedLikelihood
  p_goal: 0.95            # likelihood of a confident, close goal detection
  goal_decay: 4.0         # m; goal evidence weight exp(-d / goal_decay)
  p_recp_far: 0.3         # receptacle surface seen from far: something may be there unseen
  p_recp_checked: 1.0e-5  # receptacle surface seen from close without a goal detection
  p_background_close: 1.0e-5  # any other surface seen from close without a goal detection
  p_background_far: null  # other surfaces seen from far (null = p0, no information)
  close_distance: 1.0     # m; full "checked" weight up to here (detic_like finds a cup ~85%) ...
  far_distance: 2.0       # m; ... falling linearly to 0 here (far weight = 1 - close weight)

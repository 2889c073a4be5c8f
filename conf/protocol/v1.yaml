# The search protocol of the paper-era tables (docs/results/test200_v1, test200_fp32): no passage
# blocking, no look-around, a "checked" surface can be raised again by far views, and POLo's rays
# span every elevation. Each value lands in its component (agent, mapper, scorer) by
# interpolation; this node itself is no part of a run's identity (its values are, where they
# land). docs/search.md explains each option; conf/protocol/v2.yaml is the adopted protocol.
block_stalled_passage: false   # agent.*: the progress watchdog also blocks the gap it gave up on
look_around: none              # scorer agents: none | start | goals (FBE never looks around)
approach_guard: false           # agent.*: keep approaching a found voxel while its p >= p_stop
stop_at_rejected: false        # agent.*: STOP near a found goal also after its approach was given up
stop_in_view: false            # agent.*: STOP only where the map has the found voxel in view
approach_reach: null           # agent.*: m, approach a found goal to the cells within this reach when the near ring is out of reach
detection_target: null         # agent.*: a detector score at which a frame's goal pixels (on the receptacle) are a found goal
approach_sources: any          # agent.*: any | explored, the ring cells the approach to a found goal plans to
confirm_stop: null             # agent.*: frames within reach of a found goal to wait for a detection of it before a STOP (null: STOP at once)
p_min: 1.0e-6                  # mapper: the object probability's lower clamp (how far close misses can push a voxel)
success_cells: navigable       # sim (evaluation): navigable | any, where a STOP within reach that sees the goal counts
checked_for_good: null         # mapper: m within which a look without a goal detection checks a surface
checked_rule: floor            # mapper: floor | no_far_raise
unsupported_goal: checked      # mapper: checked | ignore, a goal detection with no receptacle pixel near it
detected_miss_scale: 1.0       # mapper: (0, 1], the weight of a miss on a voxel that had a goal detection
support_memory: 0.0            # mapper: m (0 = off), a goal pixel is also supported by a receptacle voxel an earlier frame detected this close below / around it
elevation_deg: null            # scorers with a ray set (polo, polo_r, polo_exact, gain): null = all
polo2d_floor_is_obstacle: true # scorer=polo_2d: the floor's own layer makes a 2D column occupied (false: only what stands on it)
polo2d_column_prob: max        # scorer=polo_2d: a 2D column's probability, max over the column | support (the voxels an object can rest on)
planner_resolution: 0.1        # planner: m per planning cell (the mapper's 2D map is 0.05)
spent_gain: null               # scorer agents: m^2 below which a reached goal is spent (its surroundings no goals)
fine_clearance: false          # planner: clearance at the map's 5 cm, FMM on the pooled cells
planner_tight_speed: null      # planner: null | (0, 1], the speed of cells that clear the robot's radius but not its margin
polonet_checkpoint: null       # scorer=polonet: the network labelled under this protocol (null = polonet.pt)

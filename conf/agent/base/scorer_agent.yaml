# @package agent
# What every scorer agent shares: the goal is the best candidate cell of its scorer,
# (explore + beta * exploit) * exp(-lambda_ * path distance). Not an agent on its own: an agent
# YAML takes it as a default and names itself and its scorer, e.g. conf/agent/polo_r.yaml:
#   defaults: [base/scorer_agent@_here_, /scorer@scorer: polo_r, _self_]
#   name: polo_r
_target_: polo.agents.map_agent.ScorerAgent
name: ???                 # results and table rows are keyed by it
scorer: ???               # the scorer node (select_candidates, sums, uses_beta)
beta: 5.0                 # weight of exploitation (eq. 3); no effect when scorer.uses_beta is false
lambda_: 0.1              # path-cost decay exp(-lambda d_z), 1/m
planner: ${planner}
replan_every: 30          # steps between full goal re-selections (K); reached goals re-select lazily
field_every: 4            # steps a path field is reused before re-planning on the new map
p_stop: 0.6               # a goal voxel with p >= p_stop counts as found
stop_distance: 0.8        # m, STOP this close to the found goal (success needs <= 1.0)
goal_reached: 0.3         # m, a navigation goal counts as reached
grid_size: 192            # scoring grid cells per side (10 cm)
min_goal_distance: 0.5    # m, candidates closer than this are not goals
switch_margin: 0.2        # keep the current goal unless a candidate scores this much higher
lazy_rescore: 16          # a goal reached between full scorings re-scores only the 16 best cached candidates (0 = off)
spent_gain: ${protocol.spent_gain}  # m^2: a reached goal whose visit added less explored area is spent (null = off)
spent_radius: 0.75        # m, candidates this close to a spent goal are not goals
block_stalled_passage: ${protocol.block_stalled_passage}  # true: the progress watchdog also blocks the passage it gave up on
approach_guard: ${protocol.approach_guard}  # keep approaching a found voxel while p >= p_stop (else: the most probable)
stop_at_rejected: ${protocol.stop_at_rejected}  # STOP near a found goal also after its approach was given up
stop_in_view: ${protocol.stop_in_view}  # STOP only where the map has the found voxel in view (else walk to such a cell)
approach_reach: ${protocol.approach_reach}  # m: also approach a found goal to within this reach when the near ring is out of reach
detection_target: ${protocol.detection_target}  # a detector score that makes a frame's goal pixels a found goal
look_around: ${protocol.look_around}  # none | start | goals: a full turn at the start (and on each reached goal)
forward_step: ${sim.forward_step}
turn_deg: ${sim.turn_deg}
seed: 0

# Procedural multi-room houses in MuJoCo; see polo/sim/ (its __init__ lists a module per concern).
_target_: polo.sim.mujoco_sim.MujocoHouseSim
seed: 7                      # house seed for runner=house (episodes use their own split seeds)
camera:                      # robot depth camera (OVMM field of view, smaller image)
  _target_: polo.types.CameraSpec
  width: 120                 # image width, pixels (portrait)
  height: 160                # image height, pixels
  hfov_deg: 42.0             # horizontal field of view, degrees (vertical follows, square pixels)
  mount_height: 1.31         # camera height above the floor, m
  tilt_deg: -30.0            # camera pitch, degrees (negative looks down)
  max_depth: 10.0            # depth range, m; farther pixels are inf with id -1
  ref_width: 480             # real camera width the detector model scales to, pixels
  ref_height: 640            # real camera height, pixels
robot_radius: 0.17           # robot disc radius for collisions and navigability, m
robot_height: 1.4            # obstacles are things between 0.1 m and this height, m
forward_step: 0.25           # MOVE_FORWARD distance, m (stops at contact)
turn_deg: 30.0               # TURN_LEFT / TURN_RIGHT angle, degrees
max_steps: 1250              # episode step budget
backend: egl                 # egl (OpenGL renderer, needs MUJOCO_GL=egl) | raycast (mj_multiRay, no GL)
render_rgb: false            # also render RGB (needs GL) for recordings
raycast_threads: 2           # threads splitting the rays of backend=raycast
success_distance: 1.0        # success: STOP within this horizontal distance of a goal, in view, m
success_cells: ${protocol.success_cells}  # navigable: only in cells whose centre the robot's disc can take |
                             # any: every cell in reach that sees the goal (the robot's own cell at the edge of the free space counts)
min_start_distance: 3.0      # min geodesic from the start pose to the success region, m
start_clearance: 0.25        # m, min distance from the start to any obstacle: the planner inflates
                             # obstacles by robot_radius + its margin (0.20), plus half a 0.1 m cell
min_start_area: 4.0          # m^2, min area of the start's connected region of such cells
nav_resolution: 0.05         # navigability / geodesic grid cell size, m
goal_categories: null        # restrict goal object categories (list), null = all
num_test_houses: 12          # houses of the fixed test split (seeds from 10000)
num_test_episodes: 200       # episodes of the fixed test split
episodes_per_house: 10       # train / val episodes per house (seeds from 100000 / 20000)
house_cache_size: 16         # compiled houses kept in memory
min_rooms: 5                 # fewest rooms per house (3-10)
max_rooms: 10                # most rooms per house (<= 10)
room_area: [14.0, 24.0]      # mean room area range, m^2 (sets the footprint)
max_size: 20.0               # longest footprint side, m
min_room_dim: 2.6            # narrowest room, m
door_width: [0.9, 1.2]       # doorway width range, m
extra_door_prob: 0.3         # chance of a door on a non-tree shared wall (loops)
clutter: true                # add plants, boxes, lamps, bins
max_objects_per_receptacle: 6  # cap on small objects per receptacle
min_receptacles: 15          # furniture is topped up to at least this many receptacles

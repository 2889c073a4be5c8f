# Geodesic planner on the agent's own 2D map (Fast Marching Method, scikit-fmm).
_target_: polo.planning.planner.GeodesicPlanner
resolution: ${protocol.planner_resolution}  # m, planning cell (multiple of the mapper's 5 cm)
robot_radius: ${sim.robot_radius}     # m, obstacle inflation
inflation_margin: 0.03                # m, extra clearance
margin: 1.5                           # m, planning window beyond the known map
fine_clearance: ${protocol.fine_clearance}  # true: inflate at the map's 5 cm, plan on pooled cells, check steps at 5 cm
tight_speed: ${protocol.planner_tight_speed}  # null: free = clearance of radius + margin | (0, 1]: also the cells clearing the bare radius, at this speed

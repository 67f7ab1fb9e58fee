# The swarm's plan, published by the planner on /swarm/plan (reliable, transient-local).

std_msgs/Header header            # stamp: time the plan was made; frame_id "world"
uint32 plan_id                    # 0 for the first plan, +1 for each replan
string reason                     # why: initial, threat (the moving obstacle), service (/swarm/replan), takeover
uint32[] replanned_ids            # the UAVs this plan planned anew (the others keep their paths)
string algorithm                  # "fovppso", "vppso", "pso" or "straight"
uint64 seed                       # seed of the optimizer's random generator
float64 cruise_speed              # m/s, nominal speed of the time parameterization of the paths
uint32[] uav_ids                  # uav_ids[i] flies paths[i]
nav_msgs/Path[] paths             # waypoints (m); pose stamps = planned passing times
PathCost[] costs                  # costs[i] belongs to uav_ids[i]
float64 total_fitness             # F = sum over UAVs of f_LE + f_TR + f_CO (+ constraint penalties)
float64 planning_time             # s, wall time spent planning

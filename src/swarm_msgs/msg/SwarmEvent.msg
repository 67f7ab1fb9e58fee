# Safety events from world_sim on /world/events (reliable): collisions and clearance breaches.

uint8 KIND_TERRAIN=0              # clearance to the terrain below min_clearance
uint8 KIND_OBSTACLE=1             # inside a static cylinder's safety radius
uint8 KIND_DYNAMIC_OBSTACLE=2     # inside the dynamic obstacle's safety radius
uint8 KIND_UAV=3                  # two UAVs closer than d_safe
uint8 KIND_GOAL_REACHED=4         # UAV within goal tolerance
uint8 KIND_PLAN_INFEASIBLE=5      # the plan's path of uav_id violates constraint on leg (its worst violation)
uint8 KIND_PLAN_REFUSED=6         # the plan (other_id = its id) has infeasible UAVs: refused, nothing flies
uint8 KIND_GEOFENCE=7             # outside the flying range or above the ceiling (distance = signed margin)

std_msgs/Header header
uint8 kind
uint32 uav_id
int32 other_id                    # obstacle or UAV id; -1 for terrain/goal
float64 distance                  # m, measured clearance/separation
float64 threshold                 # m, the limit that was crossed
geometry_msgs/Point position      # m, where the UAV was
# Plan events (issue #25; bags recorded before lack these fields): the planner's diagnosis
# (swarm_planner.mission.diagnosis: kind, leg from 0, amount in distance (m or deg), other in other_id).
string constraint                 # terrain, leg_length, turn, climb, altitude, obstacle, moving_obstacle, separation
int32 leg                         # -1: parked at the goal after arrival

# Cost breakdown and feasibility of one UAV's planned path (paper Eqs. 3-11).

uint32 uav_id
float64 length                    # f_LE, m: sum of leg lengths
float64 terrain                   # f_TR: Q / avg R, or the penalty epsilon if the path enters the terrain
float64 collision                 # f_CO: P_co x number of d_safe violations
float64 constraint_penalty        # penalty added to the fitness for Eqs. (8)-(11)
uint32 constraint_violations      # number of violated constraint instances, Eqs. (8)-(11)
float64 min_terrain_clearance     # m, over densely sampled path points
float64 min_obstacle_clearance    # m, to static and dynamic obstacles (inf if none)
float64 min_uav_separation        # m, to higher-priority UAVs at equal time (inf if none)
bool feasible                     # collision-free, terrain-clear and all constraints met

# The infeasibility diagnosis (swarm_planner.mission.diagnosis), one entry per violated constraint,
# worst first within each kind; empty for a feasible path. Added in issue #24: bags recorded before
# it lack these fields (report reads them as empty).
string[] violation_kinds          # terrain, leg_length, turn, climb, altitude, obstacle, moving_obstacle, separation
int32[] violation_legs            # leg index from 0 at the start; -1: parked at the goal after arrival
float64[] violation_amounts       # by how much: m below the clearance / outside / above / inside d_safe, or deg
int32[] violation_others          # separation: the other UAV's id; obstacles: the obstacle's index; else -1

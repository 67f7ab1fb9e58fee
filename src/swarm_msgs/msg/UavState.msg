# State of one UAV, published by world_sim on /uavN/state (reliable: the lockstep control loop).
# Frame: "world", ENU (x east, y north, z up), SI units.

uint8 MODE_IDLE=0        # on the ground / not yet commanded
uint8 MODE_FLYING=1      # following commands
uint8 MODE_HOLDING=2     # agent holds (no plan or stale inputs)
uint8 MODE_ARRIVED=3     # within goal tolerance
uint8 MODE_COLLIDED=4    # hit terrain, an obstacle or another UAV

std_msgs/Header header            # stamp: simulation time of this state
uint32 uav_id                     # 0 = leader, 1..N-1 = followers (paper Table 3 order)
geometry_msgs/Point position      # m
geometry_msgs/Vector3 velocity    # m/s, inertial
float64 heading                   # chi, rad, from +x towards +y
float64 flight_path_angle         # gamma, rad, positive climbing
float64 airspeed                  # V, m/s (no wind: equals ground speed)
uint8 mode                        # one of MODE_*
int32 plan_id                     # the swarm plan in force at this stamp (-1: none yet)

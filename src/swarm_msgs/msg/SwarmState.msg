# The states of every UAV at one control instant, published by world_sim on /swarm/states
# (reliable): the /uavN/state messages of that instant in one message, for the nodes that follow
# the whole swarm (run monitor, planner, grouped agents). One message per instant instead of one
# per UAV (the per-message cost of DDS is most of the control loop's CPU), and flat arrays
# instead of a UavState[]: rclpy converts a float64[] at once but a nested message field by field
# (measured: 1.9 ms per receiver to take 100 UavState, 0.01 ms for arrays of the same states).
# Entry k of every array belongs to UAV uav_ids[k]. Frame "world", ENU, SI units, as UavState.

std_msgs/Header header            # stamp: simulation time of the states; frame "world"
int32 plan_id                     # the swarm plan in force at this stamp (-1: none yet)
uint32[] uav_ids                  # in the scenario's order
float64[] positions               # m, 3 per UAV: x0 y0 z0 x1 y1 z1 ...
float64[] velocities              # m/s, inertial, 3 per UAV
float64[] headings                # chi, rad, from +x towards +y (of the air-relative velocity)
float64[] flight_path_angles      # gamma, rad, positive climbing
float64[] airspeeds               # V, m/s
uint8[] modes                     # UavState.MODE_*

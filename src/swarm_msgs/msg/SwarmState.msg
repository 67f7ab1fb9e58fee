# The states of every UAV at one control instant, published by world_sim on /swarm/states
# (reliable): the /uavN/state messages of that instant in one message, for the nodes that follow
# the whole swarm (run monitor, planner). One message per instant instead of one per UAV: the
# per-message cost of DDS is most of the control loop's CPU.

std_msgs/Header header            # stamp: simulation time of the states; frame "world"
UavState[] states                 # one per UAV, in the scenario's order

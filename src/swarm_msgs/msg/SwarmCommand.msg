# The commanded accelerations of several UAVs for one control instant, published on
# /swarm/commands (reliable) by an agent process that runs several agents (agent_node --group,
# command_output: swarm_commands): the /uavN/cmd_accel messages of that process and instant in
# one message. One message per process and instant instead of one per UAV: the per-message cost
# of DDS is most of the control loop's CPU. Frame: "world", ENU, m/s^2.

std_msgs/Header header                     # stamp: the state stamp these commands answer
uint32[] uav_ids                           # the UAVs commanded
geometry_msgs/Vector3[] accelerations      # one per uav_ids entry

# The formation statuses of several agents of one status instant, published on
# /swarm/formation_status (reliable, transient local) by an agent process that runs several agents
# (agent_node --group, command_output: swarm_commands): the /uavN/formation_status messages of
# that process and instant in one message (those go out too, but only while someone subscribes
# to them). The run monitor takes these; bags and the Foxglove bridge take /uavN/formation_status.

std_msgs/Header header            # stamp: the status instant (the state stamp answered)
FormationStatus[] statuses        # one per agent of the process with a status at that instant

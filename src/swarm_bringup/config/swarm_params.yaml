# ROS parameters of the swarm's nodes that a run sets differently from the nodes' own defaults.
# Every parameter, its default, meaning and range is declared once in its package's table
# (world_sim.world_parameters, swarm_planner.planner_parameters, uav_agent.agent_parameters,
# swarm_bringup.bringup_parameters; `ros2 param describe NODE NAME` shows them). This file holds only
# what differs, and says why: tests/test_node_parameters.py refuses a value equal to its default.
# Used unchanged by ./scripts/swarm run and by swarm.launch.py; --set NODE:NAME:=VALUE (launch:
# set:="NODE:NAME:=VALUE; ...") overrides single values. Units SI.

planner:
  ros__parameters:
    use_sim_time: true  # its timers and stamps run on the world's /clock

recorder:
  ros__parameters:
    use_sim_time: true  # bag timestamps in simulated time

/**/agent:
  ros__parameters:
    # The agent's time is the stamps of the states it answers: it reads no clock, so it needs no
    # /clock subscription (one per agent node: 100 more shared-memory deliveries per control
    # instant at 100 UAVs, measured as 16 % of world_sim's samples at 30 UAVs). true works too.
    use_sim_time: false

# ROS parameters of every node of the swarm. Used unchanged by ./scripts/swarm run (the launcher)
# and by the launch file (ros2 launch swarm_bringup swarm.launch.py); command-line options of
# either override single values. Units SI.

world_sim:
  ros__parameters:
    dynamics_model: fixed_wing      # fixed_wing (paper §4.1) | double_integrator
    step_size: 0.05                 # s, fixed integration step
    real_time_factor: 1.0           # simulated s per wall s (the launcher sets it from --rtf)
    tick_period: 0.02               # wall s between updates and state publications
    goal_tolerance: 150.0           # m, distance to the goal that counts as arrived
    initial_speed: -1.0             # m/s along start->goal; < 0: the scenario's cruise speed
    wait_for_agents: true           # hold the clock at 0 until the plan and every agent's first command
    command_timeout: 3.0            # simulated s after which a silent agent's last command is dropped
    marker_period: 1.0              # wall s between RViz marker updates

planner:
  ros__parameters:
    use_sim_time: true
    algorithm: fovppso              # fovppso | vppso | pso | fopso | straight
    seed: 0
    n_waypoints: 4                  # K free waypoints per path
    n_particles: 40
    max_iterations: 150
    replan_iterations: 60
    attempts: 3                     # optimizer runs per UAV at most, until its path is feasible
    replan_attempts: 1              # the same when replanning (a late plan is worse than a worse one)
    replan_on_threat: true
    threat_check_period: 2.0        # simulated s
    min_replan_interval: 20.0       # simulated s
    replan_lead_factor: 1.5
    safety_margin: 100.0            # m added to d_safe when planning (tracking-error room)
    progress_stride: 5
    # Optimizer settings per algorithm as key=value,... (swarm_planner.optim; "" = its defaults).
    # The planner's FO-VPPSO reads Eq. (46) literally, V·β·a(t), and Eq. (45) by its prose: the
    # reference-code power form |V|^(β·a) drifts by up to 1 per component, as wide as the box of
    # the waypoint offsets, and its scenario-2 replans came late and unsafe (README, Table 6).
    fovppso_options: "inertia=scaled,beta_rule=shortfall"
    vppso_options: ""
    pso_options: ""
    fopso_options: ""

recorder:
  ros__parameters:
    use_sim_time: true

/**/agent:
  ros__parameters:
    use_sim_time: true

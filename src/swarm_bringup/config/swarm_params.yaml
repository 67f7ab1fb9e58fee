# ROS parameters of every node of the swarm. Used unchanged by ./scripts/swarm run (the launcher)
# and by the launch file (ros2 launch swarm_bringup swarm.launch.py); command-line options of
# either override single values. Units SI.

world_sim:
  ros__parameters:
    dynamics_model: fixed_wing      # fixed_wing (paper §4.1) | double_integrator
    step_size: 0.05                 # s, fixed integration step
    stepping: lockstep              # lockstep (reproducible, fixed control period) | free (wall-clock ticks)
    control_period: 0.1             # s of simulated time between control instants (lockstep), k x step_size
    real_time_factor: 0.0           # lockstep: speed cap, 0 = as fast as the nodes allow; free: the speed (> 0)
    tick_period: 0.02               # wall s between free-mode updates and lockstep timeout checks
    heartbeat_period: 0.2           # wall s between start-up heartbeats (the states of t = 0, until all are ready)
    planning_heartbeat_period: 1.0  # wall s between them while no plan is out yet (nobody can command; CPU to the planner)
    agent_timeout: 2.0              # lockstep: wall s an agent may stay silent before it is not waited for
    wait_for_planner: true          # lockstep: wait for the planner's answer to every obstacle observation
    planner_timeout: 10.0           # lockstep: wall s the planner may stay silent before it is not waited for
    plan_timeout: 120.0             # lockstep: wall s to wait for an announced replan before flying on
    goal_tolerance: 150.0           # m, distance to the goal that counts as arrived
    initial_speed: -1.0             # m/s along start->goal; < 0: the scenario's cruise speed
    wait_for_agents: true           # hold the clock at 0 until the plan and every agent's first command
    command_timeout: 3.0            # simulated s after which a silent agent's last command is dropped
    disturbance_seed: -1            # turbulence seed of the scenario's disturbances.wind (>= 0); -1: the scenario's seed
    odometry_period: 0.5            # simulated s between nav_msgs/Odometry publications (0: every state)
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
    stepping: lockstep              # lockstep: threat checks on observations, planning latency simulated
    replan_latency: 10.0            # lockstep: simulated s from a replan request to the new plan taking effect
    replan_lead_factor: 1.5         # free stepping: safety factor on the measured planning delay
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
    # The agent's time is the stamps of the states it answers: it reads no clock, so it needs no
    # /clock subscription (one per agent node: 100 more shared-memory deliveries per control
    # instant at 100 UAVs, measured as 16 % of world_sim's samples at 30 UAVs). true works too.
    use_sim_time: false
    wait_for_neighbours: true       # command for stamp t once the neighbours' states of t are there
    sync_timeout: 1.0               # wall s to wait for them (and the plan in force) before commanding anyway

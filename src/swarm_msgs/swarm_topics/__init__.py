"""Every topic and service name of the swarm, and the QoS each one uses, defined once
(names and QoS only: the process conventions are in ``swarm_node``).

The control loop (UAV states, commands, formation status, obstacle observations, the planner's
lockstep answers) is reliable with a deep keep-last history: in lockstep the world waits for
answers to every state it publishes, so a lost sample would stall it or change the run, and the
monitor and recorder must see every sample. Reliable writers still serve best-effort readers
(`ros2 topic echo`, RViz). Pure visualization telemetry (odometry, markers' companions) is
best-effort with a small depth: a late sample is worth less than the next one. Plans and events
are reliable; plans (and the planner's progress history) are also transient-local so that a
late-joining node (a recorder, RViz) receives the current plan and how it was found.
"""

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

TELEMETRY_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
CONTROL_QOS = QoSProfile(  # states, commands, obstacle observations, planner sync
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
STATUS_QOS = QoSProfile(  # formation status: the last 200 (100 s) kept, so a monitor joining late misses none
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
PLAN_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
EVENT_QOS = QoSProfile(  # kept for late joiners: the plan's feasibility goes out before the monitor may be up
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
PROGRESS_QOS = QoSProfile(  # a plan's whole optimizer history, kept for late joiners (recorder)
    history=HistoryPolicy.KEEP_LAST,
    depth=5000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
ODOMETRY_INPUT_QOS = QoSProfile(  # agents reading nav_msgs/Odometry: best effort matches any publisher
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

CLOCK = "/clock"
PLAN = "/swarm/plan"
SWARM_STATES = "/swarm/states"  # swarm_msgs/SwarmState: every UAV's state of one control instant in one message
SWARM_COMMANDS = "/swarm/commands"  # swarm_msgs/SwarmCommand: one agent process's commands of one instant
SWARM_FORMATION_STATUS = "/swarm/formation_status"  # swarm_msgs/FormationStatusArray: one process's statuses
PLANNER_PROGRESS = "/swarm/planner_progress"
PLANNER_SYNC = "/swarm/planner_sync"  # swarm_msgs/PlannerSync: the planner's answers to obstacle observations
REPLAN_SERVICE = "/swarm/replan"
OBSTACLES = "/world/obstacles"
RUN_RECORD = "/world/run"  # std_msgs/String: the run's command line and settings (JSON; transient-local) for bags
SCENARIO = "/world/scenario"  # std_msgs/String: the scenario YAML text (transient-local), so bags are self-contained
EVENTS = "/world/events"
DIAGNOSTICS = "/diagnostics"  # diagnostic_msgs/DiagnosticArray: every UAV's and the world's health (world_sim.health)
DIAGNOSTICS_QOS = 10  # as every diagnostic_updater publisher: reliable, volatile, depth 10
MARKERS = "/world/markers"
MARKERS_STATIC = "/world/markers_static"


def uav_namespace(uav_id: int) -> str:
    """Namespace of one UAV: /uav0 is the leader, /uav1.. the followers."""
    return f"/uav{int(uav_id)}"


def uav_state(uav_id: int) -> str:
    """swarm_msgs/UavState of one UAV (world_sim -> agents, recorders, foreign nodes; published while someone
    subscribes: the monitor, the planner and grouped agents take SWARM_STATES)."""
    return f"{uav_namespace(uav_id)}/state"


def uav_odom(uav_id: int) -> str:
    """nav_msgs/Odometry of one UAV (world ENU pose, body-frame twist): for RViz, bags, and agents on odometry."""
    return f"{uav_namespace(uav_id)}/odom"


def uav_path(uav_id: int) -> str:
    """nav_msgs/Path planned for one UAV (planner -> agent), reliable + transient-local."""
    return f"{uav_namespace(uav_id)}/path"


def uav_command(uav_id: int) -> str:
    """geometry_msgs/AccelStamped commanded acceleration of one UAV (agent -> world_sim; grouped agents
    with ``command_output: swarm_commands`` send SWARM_COMMANDS instead)."""
    return f"{uav_namespace(uav_id)}/cmd_accel"


def uav_velocity_command(uav_id: int) -> str:
    """geometry_msgs/TwistStamped velocity setpoint of one UAV (agent -> autopilot; optional)."""
    return f"{uav_namespace(uav_id)}/cmd_vel"


def uav_formation_status(uav_id: int) -> str:
    """swarm_msgs/FormationStatus of one UAV's agent (grouped agents with ``command_output: swarm_commands``:
    only while someone subscribes; their process sends SWARM_FORMATION_STATUS)."""
    return f"{uav_namespace(uav_id)}/formation_status"

"""world_sim's ROS parameters: names, defaults, descriptions, which are read-only (config/swarm_params.yaml)."""

from __future__ import annotations

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

MODELS = ("fixed_wing", "double_integrator")
STEPPING = ("lockstep", "free")

PARAMETERS = (  # (name, default, description, read-only)
    ("scenario", "", "Path of the scenario YAML (see config/scenario1.yaml)", True),
    ("dynamics_model", "fixed_wing", f"Vehicle model: one of {', '.join(MODELS)}", True),
    ("climb_rate_max", 10.0, "Fixed-wing climb-rate limit lambda_max, m/s (> 0)", True),
    ("climb_rate_min", -10.0, "Fixed-wing sink-rate limit lambda_min, m/s (< 0)", True),
    ("step_size", 0.05, "Integration step, simulated seconds (> 0)", True),
    ("stepping", "lockstep", "lockstep (fixed control period, waits for every agent) | free (wall-clock ticks)", True),
    ("control_period", 0.1,
     "Lockstep: simulated seconds between control instants, a multiple of step_size (> 0)", True),
    ("real_time_factor", 1.0,
     "Simulated seconds per wall second: free mode's speed (> 0), lockstep's cap (0: none)", False),
    ("tick_period", 0.02, "Wall seconds between free-mode updates and lockstep timeout checks (> 0)", True),
    ("heartbeat_period", 0.2,
     "Wall seconds between start-up heartbeats, the states of t = 0 until every node is ready (> 0)", True),
    ("planning_heartbeat_period", 1.0,
     "Wall seconds between start-up heartbeats while no plan is out (nobody can command yet; > 0)", True),
    ("agent_timeout", 2.0, "Lockstep: wall seconds without a command before an agent is not waited for (> 0)", False),
    ("wait_for_planner", True, "Lockstep: wait for the planner's answer to each obstacle observation", True),
    ("planner_timeout", 10.0,
     "Lockstep: wall seconds without a planner answer before it is not waited for (> 0)", False),
    ("plan_timeout", 120.0, "Lockstep: wall seconds to wait for an announced replan before flying on (> 0)", False),
    ("goal_tolerance", 150.0, "Distance to the goal counted as arrived, m (> 0)", True),
    ("initial_speed", -1.0, "Initial speed along the start-goal direction, m/s; < 0: scenario cruise speed", True),
    ("wait_for_agents", True, "Hold the clock at 0 until the plan and a command from every UAV arrived", False),
    ("command_timeout", 3.0, "Simulated seconds after which a UAV's last command is dropped (> 0)", True),
    ("disturbance_seed", -1,
     "Turbulence seed of the scenario's disturbances.wind (>= 0); -1: the scenario's own seed", True),
    ("checkpoint", "",
     "File to checkpoint the simulation to (every checkpoint_period) and to resume from when it exists "
     "at start-up; empty: none", True),
    ("checkpoint_period", 2.0, "Wall seconds between checkpoints (> 0)", True),
    ("end_time", 0.0, "Simulated seconds after which the world stops advancing (> 0; 0: when every UAV is done)", True),
    ("start_after_subscribers", [""],
     "Hold the clock at 0 until the states reach these nodes (e.g. recorder) on /swarm/states or /uavN/state", True),
    ("odometry_period", 0.5,
     "Simulated seconds between nav_msgs/Odometry publications (>= 0; 0: with every state)", True),
    ("marker_period", 1.0, "Wall seconds between RViz marker updates (> 0)", False),
)


def declare_world_parameters(node: Node) -> None:
    """Declare every world_sim parameter on ``node`` with its descriptor."""
    for name, default, description, read_only in PARAMETERS:
        node.declare_parameter(name, default, ParameterDescriptor(description=description, read_only=read_only))

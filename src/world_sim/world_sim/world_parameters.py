"""world_sim's ROS parameters as one plain table (defaults, meanings, ranges; config/swarm_params.yaml
sets the values a run of the swarm uses), and the rule that ties several of them together."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from swarm_node.parameters import Parameter, table
from world_sim.dynamics import MODELS as VEHICLE_MODELS
from world_sim.lockstep import steps_per_period

MODELS = tuple(VEHICLE_MODELS)  # the vehicle models of world_sim.dynamics, by name
STEPPING = ("lockstep", "free")

PARAMETERS = table((
    Parameter("scenario", "", "Path of the scenario YAML (see config/scenario1.yaml)", read_only=True),
    Parameter("run_record", "{}", "The run's command line and settings (JSON), published on /world/run so that a "
              "bag records them", read_only=True),
    Parameter("dynamics_model", "fixed_wing", f"Vehicle model: one of {', '.join(MODELS)}", choices=MODELS,
              read_only=True),
    Parameter("climb_rate_max", 10.0, "Fixed-wing climb-rate limit lambda_max, m/s (> 0)",
              minimum=0.0, open_minimum=True, read_only=True),
    Parameter("climb_rate_min", -10.0, "Fixed-wing sink-rate limit lambda_min, m/s (< 0)",
              maximum=0.0, open_maximum=True, read_only=True),
    Parameter("step_size", 0.05, "Integration step, simulated seconds (> 0)",
              minimum=0.0, open_minimum=True, read_only=True),
    Parameter("stepping", "lockstep", "lockstep (fixed control period, waits for every agent) | free (wall-clock "
              "ticks)", choices=STEPPING, read_only=True),
    Parameter("control_period", 0.1, "Lockstep: simulated seconds between control instants, a whole multiple of "
              "step_size (> 0)", minimum=0.0, open_minimum=True, read_only=True),
    Parameter("real_time_factor", 1.0, "Simulated seconds per wall second: free mode's speed (> 0), lockstep's cap "
              "(0: none)", minimum=0.0),
    Parameter("tick_period", 0.02, "Wall seconds between free-mode updates and lockstep timeout checks (> 0)",
              minimum=0.0, open_minimum=True, read_only=True),
    Parameter("heartbeat_period", 0.2, "Wall seconds between start-up heartbeats, the states of t = 0 until every "
              "node is ready (> 0)", minimum=0.0, open_minimum=True, read_only=True),
    Parameter("planning_heartbeat_period", 1.0, "Wall seconds between start-up heartbeats while no plan is out "
              "(nobody can command yet; > 0)", minimum=0.0, open_minimum=True, read_only=True),
    Parameter("agent_timeout", 2.0, "Lockstep: wall seconds without a command before an agent is not waited for "
              "(> 0)", minimum=0.0, open_minimum=True),
    Parameter("wait_for_planner", True, "Lockstep: wait for the planner's answer to each obstacle observation",
              read_only=True),
    Parameter("planner_timeout", 10.0, "Lockstep: wall seconds without a planner answer before it is not waited "
              "for (> 0)", minimum=0.0, open_minimum=True),
    Parameter("plan_timeout", 120.0, "Lockstep: wall seconds to wait for an announced replan before flying on (> 0)",
              minimum=0.0, open_minimum=True),
    Parameter("goal_tolerance", 150.0, "Distance to the goal counted as arrived, m (> 0)",
              minimum=0.0, open_minimum=True, read_only=True),
    Parameter("initial_speed", -1.0, "Initial speed along the start-goal direction, m/s; < 0: scenario cruise "
              "speed", read_only=True),
    Parameter("allow_infeasible", False, "Fly a first plan with infeasible UAVs (the planner's diagnosis); false: "
              "refuse it, the clock stays at 0 (a /world/events KIND_PLAN_REFUSED)", read_only=True),
    Parameter("wait_for_agents", True, "Hold the clock at 0 until the plan and a command from every UAV arrived"),
    Parameter("command_timeout", 3.0, "Simulated seconds after which a UAV's last command is dropped (> 0)",
              minimum=0.0, open_minimum=True, read_only=True),
    Parameter("disturbance_seed", -1, "Turbulence seed of the scenario's disturbances.wind (>= 0); -1: the "
              "scenario's own seed", minimum=-1, read_only=True),
    Parameter("checkpoint", "", "File to checkpoint the simulation to (every checkpoint_period) and to resume "
              "from when it exists at start-up; empty: none", read_only=True),
    Parameter("checkpoint_period", 2.0, "Wall seconds between checkpoints (> 0)",
              minimum=0.0, open_minimum=True, read_only=True),
    Parameter("end_time", 0.0, "Simulated seconds after which the world stops advancing (0: when every UAV is "
              "done)", minimum=0.0, read_only=True),
    Parameter("start_after_subscribers", [""], "Hold the clock at 0 until the states reach these nodes (e.g. "
              "recorder) on /swarm/states or /uavN/state; [\"\"]: none", read_only=True),
    Parameter("odometry_period", 0.5, "Simulated seconds between nav_msgs/Odometry publications (>= 0; 0: with "
              "every state)", minimum=0.0, read_only=True),
    Parameter("marker_period", 1.0, "Wall seconds between RViz marker updates (> 0)",
              minimum=0.0, open_minimum=True, read_only=True),
    Parameter("diagnostics_period", 1.0, "Simulated seconds between /diagnostics (every UAV's and the world's "
              "health, world_sim.health; 0: none)", minimum=0.0, read_only=True),
))


def cross_check(values: Mapping[str, Any]) -> str | None:
    """The rules between parameters (None: kept): ``real_time_factor`` 0 (no cap) only in lockstep;
    ``control_period`` a whole multiple of ``step_size``."""
    if values["real_time_factor"] == 0 and values["stepping"] != "lockstep":
        return "parameter real_time_factor: must be > 0 in free stepping (0 = no cap only in lockstep)"
    try:
        steps_per_period(float(values["control_period"]), float(values["step_size"]))
    except ValueError as error:
        return f"parameter {error}"
    return None

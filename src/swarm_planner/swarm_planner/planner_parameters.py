"""The planner node's ROS parameters: declarations (descriptors, defaults) and runtime validation."""

from __future__ import annotations

import math
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from swarm_planner.mission import DEFAULT_ITERATIONS, DEFAULT_PARTICLES, DEFAULT_WAYPOINTS, PLANNERS
from swarm_planner.optim import METHODS, parse_options

RULES = {
        "algorithm": lambda v: v in PLANNERS,
        "seed": lambda v: isinstance(v, int) and v >= 0,
        "n_waypoints": lambda v: isinstance(v, int) and v >= 1,
        "n_particles": lambda v: isinstance(v, int) and v >= 2,
        "max_iterations": lambda v: isinstance(v, int) and v >= 1,
        "replan_iterations": lambda v: isinstance(v, int) and v >= 1,
        "attempts": lambda v: isinstance(v, int) and v >= 1,
        "replan_attempts": lambda v: isinstance(v, int) and v >= 1,
        "threat_check_period": lambda v: isinstance(v, (int, float)) and math.isfinite(v) and v > 0,
        "min_replan_interval": lambda v: isinstance(v, (int, float)) and math.isfinite(v) and v >= 0,
        "replan_lead_factor": lambda v: isinstance(v, (int, float)) and math.isfinite(v) and v >= 1,
        "replan_latency": lambda v: isinstance(v, (int, float)) and math.isfinite(v) and v > 0,
        "progress_stride": lambda v: isinstance(v, int) and v >= 1,
    }


def declare_planner_parameters(node: Node) -> None:
    """Declare every planner parameter; a bad optimizer options string in the file stops here."""
    node.declare_parameter("scenario", "", ParameterDescriptor(
        description="Path of the scenario YAML", read_only=True))
    node.declare_parameter("algorithm", "fovppso", ParameterDescriptor(
        description=f"Planner: one of {', '.join(PLANNERS)}"))
    node.declare_parameter("seed", 0, ParameterDescriptor(description="Seed of the optimizer (>= 0)"))
    node.declare_parameter("n_waypoints", DEFAULT_WAYPOINTS, ParameterDescriptor(
        description="Free waypoints per path (>= 1)"))
    node.declare_parameter("n_particles", DEFAULT_PARTICLES, ParameterDescriptor(
        description="Particles per UAV (>= 2)"))
    node.declare_parameter("max_iterations", DEFAULT_ITERATIONS, ParameterDescriptor(
        description="Optimizer iterations per UAV (>= 1)"))
    node.declare_parameter("replan_iterations", DEFAULT_ITERATIONS // 2, ParameterDescriptor(
        description="Optimizer iterations per UAV when replanning (>= 1)"))
    node.declare_parameter("attempts", 3, ParameterDescriptor(
        description="Optimizer runs per UAV at most, until its path is feasible (>= 1)"))
    node.declare_parameter("replan_attempts", 1, ParameterDescriptor(
        description="Optimizer runs per UAV at most when replanning (>= 1): a late plan is worse than a "
                    "slightly worse one"))
    node.declare_parameter("replan_on_threat", True, ParameterDescriptor(
        description="Replan when the observed moving obstacle threatens the plan"))
    node.declare_parameter("threat_check_period", 2.0, ParameterDescriptor(
        description="Simulated seconds between threat checks (> 0)"))
    node.declare_parameter("min_replan_interval", 20.0, ParameterDescriptor(
        description="Simulated seconds between two threat-triggered replans (>= 0)"))
    node.declare_parameter("replan_lead_factor", 1.5, ParameterDescriptor(
        description="Free stepping: safety factor on the expected planning delay when replanning (>= 1)"))
    node.declare_parameter("stepping", "lockstep", ParameterDescriptor(
        description="lockstep (answers the world's observations, no wall-time input) | free", read_only=True))
    node.declare_parameter("replan_latency", 10.0, ParameterDescriptor(
        description="Lockstep: simulated seconds from a replan request to the new plan taking effect (> 0)"))
    node.declare_parameter("safety_margin", 100.0, ParameterDescriptor(
        description="Added to the UAV and obstacle safety distances when planning, m (>= 0): room for "
                    "tracking errors, so that flown paths keep the scenario's d_safe", read_only=True))
    node.declare_parameter("startup_state_wait", 3.0, ParameterDescriptor(
        description="Wall seconds to wait for UAV states at start-up, to detect a mid-run restart (>= 0)",
        read_only=True))
    node.declare_parameter("progress_stride", 5, ParameterDescriptor(
        description="Publish planner progress every N iterations (>= 1)"))
    for method in METHODS:
        node.declare_parameter(f"{method}_options", "", ParameterDescriptor(
            description=f"Settings of the {method} optimizer as key=value,... (swarm_planner.optim)"))
        parse_options(method, node.get_parameter(f"{method}_options").value)  # a bad file value stops here


def parameter_error(name: str, value: Any) -> str | None:
    """Why ``value`` is not acceptable for parameter ``name`` at runtime, or None."""
    method = name.removesuffix("_options")
    if method in METHODS:
        try:
            parse_options(method, value if isinstance(value, str) else "=")
        except ValueError as error:
            return f"invalid value for {name}: {error}"
    rule = RULES.get(name)
    if rule is not None and not rule(value):
        return f"invalid value {value!r} for {name}"
    return None

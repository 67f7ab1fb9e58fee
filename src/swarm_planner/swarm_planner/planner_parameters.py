"""The planner node's ROS parameters as one plain table (defaults, meanings, ranges; config/swarm_params.yaml
sets the values a run of the swarm uses), and the rule on the optimizer option strings."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from swarm_node.parameters import Parameter, table
from swarm_node.parameters import parameter_error as spec_error
from swarm_planner.mission import (
    DEFAULT_ATTEMPTS,
    DEFAULT_ITERATIONS,
    DEFAULT_PARTICLES,
    DEFAULT_REPAIR_BUDGET,
    DEFAULT_WAYPOINTS,
    PLANNERS,
)
from swarm_planner.optim import METHODS, parse_options
from world_sim.world_parameters import STEPPING

# The planner's FO-VPPSO reads Eq. (46) literally, V·β·a(t), and Eq. (45) by its prose: the reference-code
# power form |V|^(β·a) drifts by up to 1 per component, as wide as the box of the waypoint offsets, and its
# scenario-2 replans came late and unsafe (README, Table 6).
OPTIONS = {"fovppso": "inertia=scaled,beta_rule=shortfall"}

_POSITIVE: dict[str, Any] = {"minimum": 0.0, "open_minimum": True}  # "> 0"

PARAMETERS = table((
    Parameter("scenario", "", "Path of the scenario YAML", read_only=True),
    Parameter("algorithm", "fovppso", f"Planner: one of {', '.join(PLANNERS)}", choices=PLANNERS),
    Parameter("seed", 0, "Seed of the optimizer (>= 0)", minimum=0),
    Parameter("n_waypoints", DEFAULT_WAYPOINTS, "Free waypoints per path (>= 1)", minimum=1),
    Parameter("n_particles", DEFAULT_PARTICLES, "Particles per UAV (>= 2)", minimum=2),
    Parameter("max_iterations", DEFAULT_ITERATIONS, "Optimizer iterations per UAV (>= 1)", minimum=1),
    Parameter("replan_iterations", 60, "Optimizer iterations per UAV when replanning (>= 1)", minimum=1),
    Parameter("attempts", DEFAULT_ATTEMPTS, "Optimizer runs per UAV at most in the priority pass, until its path "
              "is feasible (>= 1)", minimum=1),
    Parameter("repair_budget", DEFAULT_REPAIR_BUDGET, "Objective evaluations of the repair phase after the priority "
              "pass at most, as a multiple of the pass's (>= 0; 0: no repair); plans and replans", minimum=0.0),
    Parameter("replan_attempts", 1, "Optimizer runs per UAV at most when replanning (>= 1): a late plan is worse "
              "than a slightly worse one", minimum=1),
    Parameter("replan_on_threat", True, "Replan when the observed moving obstacle threatens the plan"),
    Parameter("threat_check_period", 2.0, "Simulated seconds between threat checks (> 0)", **_POSITIVE),
    Parameter("min_replan_interval", 20.0, "Simulated seconds between two threat-triggered replans (>= 0)",
              minimum=0.0),
    Parameter("replan_lead_factor", 1.5, "Free stepping: safety factor on the expected planning delay when "
              "replanning (>= 1)", minimum=1.0),
    Parameter("stepping", "lockstep", "lockstep (answers the world's observations, no wall-time input) | free",
              choices=STEPPING, read_only=True),
    Parameter("replan_latency", 10.0, "Lockstep: simulated seconds from a replan request to the new plan taking "
              "effect (> 0)", **_POSITIVE),
    Parameter("safety_margin", 100.0, "Added to the UAV and obstacle safety distances when planning, m (>= 0): room "
              "for tracking errors, so that flown paths keep the scenario's d_safe", minimum=0.0, read_only=True),
    Parameter("startup_state_wait", 3.0, "Wall seconds to wait for UAV states at start-up, to detect a mid-run "
              "restart (>= 0)", minimum=0.0, read_only=True),
    Parameter("progress_stride", 5, "Publish planner progress every N iterations (>= 1)", minimum=1),
    *(Parameter(f"{method}_options", OPTIONS.get(method, ""), f"Settings of the {method} optimizer as key=value,... "
                "(swarm_planner.optim; empty: its defaults)") for method in METHODS),
))


def options_error(values: Mapping[str, object]) -> str | None:
    """The planner's rule beyond single ranges (``declare``'s cross-check): why the first ``<method>_options``
    string among ``values`` is refused by ``parse_options``, or None."""
    for method in METHODS:
        name = f"{method}_options"
        if name in values:
            try:
                parse_options(method, str(values[name]))
            except ValueError as error:
                return f"parameter {name}: {error}"
    return None


def parameter_error(name: str, value: object) -> str | None:
    """Why ``value`` is refused for planner parameter ``name`` (its table range, then ``options_error``), or None."""
    if name not in PARAMETERS:
        return f"unknown parameter {name}"
    return spec_error(PARAMETERS[name], value) or options_error({name: value})

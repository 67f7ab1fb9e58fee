"""Mission model of the swarm planner: path encoding, cost terms (paper Eqs. 3-7), constraints
(Eqs. 8-11), time parameterization and prioritized planning. Pure numpy; see each module."""

from swarm_planner.mission.constraints import ConstraintViolations, climb_angles, constraint_violations, turn_angles
from swarm_planner.mission.encoding import WaypointEncoding
from swarm_planner.mission.evaluation import CostBreakdown, MissionContext, PathCost, evaluate_paths
from swarm_planner.mission.planning import (
    DEFAULT_ATTEMPTS,
    DEFAULT_ITERATIONS,
    DEFAULT_PARTICLES,
    DEFAULT_REPAIR_BUDGET,
    DEFAULT_WAYPOINTS,
    PLANNERS,
    ConvergenceHistory,
    SwarmPlan,
    UavPlan,
    plan_swarm,
)
from swarm_planner.mission.timing import PathBundle, TimedPath, leg_lengths, sample_legs, sample_times, waypoint_times

__all__ = [
    "DEFAULT_ATTEMPTS",
    "DEFAULT_ITERATIONS",
    "DEFAULT_PARTICLES",
    "DEFAULT_REPAIR_BUDGET",
    "DEFAULT_WAYPOINTS",
    "PLANNERS",
    "ConstraintViolations",
    "ConvergenceHistory",
    "CostBreakdown",
    "MissionContext",
    "PathBundle",
    "PathCost",
    "SwarmPlan",
    "TimedPath",
    "UavPlan",
    "WaypointEncoding",
    "climb_angles",
    "constraint_violations",
    "evaluate_paths",
    "leg_lengths",
    "plan_swarm",
    "sample_legs",
    "sample_times",
    "turn_angles",
    "waypoint_times",
]

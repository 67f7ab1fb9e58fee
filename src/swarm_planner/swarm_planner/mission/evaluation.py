"""Fitness of candidate paths: the paper's per-UAV cost f_LE + f_TR + f_CO (Eq. 3) plus the
constraint penalty of Eqs. (8)-(11), with the feasibility report, in one vectorized evaluation.

This is the single implementation of the cost model: the optimizer's objective, the planner's
feasibility report and the simulator's monitor all call :func:`evaluate_paths`. A path is
feasible when it is collision-free (no d_safe violation), terrain-clear (epsilon not applied)
and meets every constraint.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swarm_planner.mission.constraints import constraint_violations
from swarm_planner.mission.costs import collision_cost, collision_violations, flight_length_cost, terrain_cost
from swarm_planner.mission.timing import PathBundle, TimedPath, sample_legs, sample_times
from world_sim.obstacles import DynamicObstacles, StaticObstacles
from world_sim.scenario import ConstraintLimits, CostParameters, SafetyDistances, Scenario
from world_sim.terrain import GaussianTerrain

if TYPE_CHECKING:
    from swarm_planner.mission.diagnosis import Violation


@dataclass(frozen=True)
class MissionContext:
    """Everything one UAV's paths are judged against."""

    terrain: GaussianTerrain
    static_obstacles: StaticObstacles
    dynamic_obstacles: DynamicObstacles
    safety: SafetyDistances
    cost: CostParameters
    constraints: ConstraintLimits
    cruise_speed: float  # m/s
    start_time: float = 0.0  # s, departure time of the evaluated paths
    others: tuple[TimedPath, ...] = field(default=())  # higher-priority UAVs (moving obstacles)
    other_ids: tuple[int, ...] = field(default=())  # their UAV ids, for the diagnosis (-1: unknown)
    dynamic_truth: bool = False  # judge the dynamic obstacles' true motion instead of the prediction
    departure_delay: float = 0.0  # s, their first leg flown this much slower (timing.py; the repair's lever)

    @classmethod
    def from_scenario(cls, scenario: Scenario, *, dynamic_obstacles: DynamicObstacles | None = None,
                      start_time: float = 0.0, others: Sequence[TimedPath] = (),
                      dynamic_truth: bool = False) -> MissionContext:
        """Context of a scenario; ``dynamic_obstacles`` overrides the scenario's (e.g. a prediction)."""
        return cls(scenario.terrain, scenario.static_obstacles,
                   scenario.dynamic_obstacles if dynamic_obstacles is None else dynamic_obstacles,
                   scenario.safety, scenario.cost, scenario.constraints, scenario.cruise_speed,
                   float(start_time), tuple(others), (-1,) * len(others), dynamic_truth)

    def with_others(self, others: Sequence[TimedPath], ids: Sequence[int] | None = None) -> MissionContext:
        """This context against ``others`` (UAV ``ids``, default -1 each)."""
        return replace(self, others=tuple(others), other_ids=tuple([-1] * len(others) if ids is None else ids))

    @cached_property
    def other_paths(self) -> PathBundle:
        """The higher-priority UAVs' paths stacked for one query per block (built once per context)."""
        return PathBundle(self.others)

    def timed(self, waypoints: ArrayLike) -> TimedPath:
        """Time-parameterize one path (P, 3) as this context flies it."""
        return TimedPath.from_waypoints(waypoints, self.cruise_speed, self.start_time,
                                        departure_delay=self.departure_delay)


@dataclass(frozen=True)
class PathCost:
    """Cost breakdown and feasibility of one path (the fields of CostBreakdown, as scalars)."""

    fitness: float  # f_LE + f_TR + f_CO + constraint_penalty
    length: float  # m
    f_le: float  # Eq. (4), in the scenario's length unit
    f_tr: float  # Eq. (5)
    f_co: float  # Eq. (7)
    constraint_penalty: float
    through_terrain: bool  # Eq. (5)'s epsilon applied
    static_violations: int  # Eq. (7) violations against static obstacles
    dynamic_violations: int  # ... the dynamic obstacles
    uav_violations: int  # ... higher-priority UAVs
    leg_length_violations: int  # Eq. (8)
    turn_violations: int  # Eq. (9)
    climb_violations: int  # Eq. (10)
    altitude_violations: int  # Eq. (11)
    constraint_violations: int  # sum of Eqs. (8)-(11)
    min_terrain_clearance: float  # m, outside the take-off/landing zones
    terrain_depth: float  # m, of the deepest sample below its required clearance (0: terrain-clear)
    min_obstacle_clearance: float  # m
    min_uav_separation: float  # m, to the other UAVs that come near (costs.near_pairs), inf if none
    feasible: bool
    violations: tuple[Violation, ...] = ()  # the diagnosis of an infeasible planned path (diagnosis.py)

    @property
    def collision_violations(self) -> int:
        return self.static_violations + self.dynamic_violations + self.uav_violations

    def as_dict(self) -> dict[str, Any]:
        values: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self)}
        values["violations"] = [violation.as_dict() for violation in self.violations]
        return values


@dataclass(frozen=True)
class CostBreakdown:
    """Cost breakdown of a batch of n paths: every PathCost field as an array (n,)."""

    fitness: NDArray[np.float64]
    length: NDArray[np.float64]
    f_le: NDArray[np.float64]
    f_tr: NDArray[np.float64]
    f_co: NDArray[np.float64]
    constraint_penalty: NDArray[np.float64]
    through_terrain: NDArray[np.bool_]
    static_violations: NDArray[np.int64]
    dynamic_violations: NDArray[np.int64]
    uav_violations: NDArray[np.int64]
    leg_length_violations: NDArray[np.int64]
    turn_violations: NDArray[np.int64]
    climb_violations: NDArray[np.int64]
    altitude_violations: NDArray[np.int64]
    constraint_violations: NDArray[np.int64]
    min_terrain_clearance: NDArray[np.float64]
    terrain_depth: NDArray[np.float64]
    min_obstacle_clearance: NDArray[np.float64]
    min_uav_separation: NDArray[np.float64]
    feasible: NDArray[np.bool_]

    def __len__(self) -> int:
        return len(self.fitness)

    def path(self, index: int) -> PathCost:
        """The breakdown of one path of the batch, as Python scalars."""
        return PathCost(**{f.name: getattr(self, f.name)[index].item() for f in fields(self)})  # no diagnosis


def evaluate_paths(paths: ArrayLike, context: MissionContext) -> CostBreakdown:
    """Eq. (3) per UAV: f_LE + f_TR + f_CO + constraint penalty of paths (n, P, 3), with feasibility."""
    paths = np.asarray(paths, dtype=float)
    samples_per_leg = context.cost.samples_per_leg
    samples = sample_legs(paths, samples_per_leg)
    times = sample_times(paths, samples_per_leg, context.cruise_speed, context.start_time, context.departure_delay)

    f_le, length = flight_length_cost(paths, context.cost.length_unit)
    terrain = terrain_cost(paths, samples, context.terrain, context.safety, context.cost)
    collisions = collision_violations(paths, samples, times, context.static_obstacles, context.dynamic_obstacles,
                                      context.other_paths, context.safety, dynamic_truth=context.dynamic_truth)
    f_co = collision_cost(collisions.count, context.cost)
    violations = constraint_violations(paths, context.constraints)
    penalty = context.cost.constraint_penalty * (violations.total + violations.excess)
    return CostBreakdown(
        fitness=f_le + terrain.cost + f_co + penalty,
        length=length, f_le=f_le, f_tr=terrain.cost, f_co=f_co, constraint_penalty=penalty,
        through_terrain=terrain.through_terrain,
        static_violations=collisions.static, dynamic_violations=collisions.dynamic, uav_violations=collisions.uav,
        leg_length_violations=violations.leg_length, turn_violations=violations.turn_angle,
        climb_violations=violations.climb_angle, altitude_violations=violations.altitude,
        constraint_violations=violations.total,
        min_terrain_clearance=terrain.min_clearance, terrain_depth=terrain.depth,
        min_obstacle_clearance=collisions.min_obstacle_clearance,
        min_uav_separation=collisions.min_uav_separation,
        feasible=(collisions.count == 0) & ~terrain.through_terrain & (violations.total == 0),
    )

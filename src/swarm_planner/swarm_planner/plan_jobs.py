"""What the planner node hands to its planning worker and gets back, and how a job's inputs are made.

Records, frozen and not mutated after they change hands: a :class:`PlanJob` (every keyword argument
of ``plan_swarm`` for one plan, decided by the replan policy on the executor thread), the worker's
:class:`PlanProgress` (one optimizer iteration) and :class:`PlanResult` (the plan, or why it failed).

The input builders are pure: a replan departs from where the current plan puts each replanned UAV
at the departure time t0 and avoids the other UAVs' current paths; a takeover (a planner started
while the UAVs fly) plans every UAV still flying from its heard state extrapolated to t0.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarm_planner.mission import SwarmPlan, TimedPath
from world_sim.scenario import Scenario
from world_sim.uav_modes import MODE_ARRIVED, MODE_COLLIDED

PARKED_UNTIL = 1e9  # s: an arrived or collided UAV stays at its goal this long, for the takeover's planning


@dataclass(frozen=True)
class HeardState:
    """The last state heard of one UAV (from /swarm/states)."""

    stamp: float  # s, simulated
    position: NDArray[np.float64]  # (3,) m
    velocity: NDArray[np.float64]  # (3,) m/s
    mode: int  # world_sim.uav_modes.MODE_*


@dataclass(frozen=True)
class PlanJob:
    """One plan for the worker: ``plan_swarm(**kwargs)`` in the planning process, and what it is for."""

    plan_id: int
    reason: str  # initial, threat, service, takeover
    replanned: tuple[int, ...]  # the UAVs planned
    start_time: float  # s, simulated: the departure t0
    whole: bool  # the plan replaces the current one (first plan, takeover), else it is merged into it
    stride: int  # progress every stride-th iteration (and the last)
    kwargs: Mapping[str, Any]  # plan_swarm's keyword arguments (scenario, method, seed, ...)

    @property
    def algorithm(self) -> str:
        return str(self.kwargs["method"])

    @property
    def iterations(self) -> int:
        return int(self.kwargs["max_iter"])


@dataclass(frozen=True)
class PlanProgress:
    """One reported optimizer iteration of one UAV's planning (for /swarm/planner_progress)."""

    plan_id: int
    uav_id: int
    algorithm: str
    iteration: int
    max_iterations: int
    best_fitness: float
    length: float
    terrain: float
    collision: float
    constraint_penalty: float
    fractional_order: float


@dataclass(frozen=True)
class PlanResult:
    """The worker's answer to a job: the plan and its wall time, or the error that ended it."""

    job: PlanJob
    plan: SwarmPlan | None
    wall: float  # s, wall time of the planning
    error: str | None = None


@dataclass(frozen=True)
class PlanInputs:
    """The scenario, starts and fixed other paths of one (re)plan."""

    scenario: Scenario
    starts: NDArray[np.float64]
    others: list[TimedPath]
    replanned: list[int]
    initial_paths: list[NDArray[np.float64]] | None = None  # warm start: the UAVs' current remaining paths
    other_ids: list[int] | None = None  # the UAV id of each of ``others``


def with_margin(scenario: Scenario, margin: float) -> Scenario:
    """The scenario the planner plans in: UAV and obstacle safety distances grown by ``margin`` m."""
    return replace(scenario, safety=replace(scenario.safety, uav=scenario.safety.uav + margin,
                                            obstacle=scenario.safety.obstacle + margin))


def replan_inputs(previous: SwarmPlan, uav_ids: Sequence[int], start_time: float, scenario: Scenario,
                  planning: Scenario, min_lead: float) -> PlanInputs | None:
    """Inputs of a replan of ``uav_ids`` departing at ``start_time`` (None: every one of them arrives within
    ``min_lead`` s of it, or is not in the plan). ``planning``: the scenario with the safety margin."""
    planned_ids = [uav.uav_id for uav in previous.uavs]
    timed = [TimedPath(uav.waypoints, uav.times) for uav in previous.uavs]
    replanned = [i for i in uav_ids if i in planned_ids
                 and timed[planned_ids.index(i)].arrival_time > start_time + min_lead]
    if not replanned:
        return None
    rows = [planned_ids.index(i) for i in replanned]
    starts = np.array([timed[row].position_at(start_time) for row in rows])
    current_paths = [np.vstack([starts[k], timed[row].waypoints[timed[row].times > start_time]])
                     for k, row in enumerate(rows)]
    others = [timed[row] for row in range(len(timed)) if row not in rows]
    other_ids = [planned_ids[row] for row in range(len(timed)) if row not in rows]
    ids = [int(uav_id) for uav_id in scenario.uav_ids]
    goals = scenario.goals[[ids.index(i) for i in replanned]]
    replanning = replace(planning, uav_ids=np.array(replanned), starts=starts, goals=goals)
    return PlanInputs(replanning, starts, others, replanned, current_paths, other_ids)


def takeover_inputs(states: Sequence[HeardState], start_time: float, scenario: Scenario,
                    planning: Scenario) -> PlanInputs:
    """Inputs of a restarted planner's plan: every UAV still flying, from its heard state (``states`` in the
    scenario's order) extrapolated at constant velocity to ``start_time``; the others parked at their goals."""
    flying = [k for k, state in enumerate(states) if state.mode not in (MODE_ARRIVED, MODE_COLLIDED)]
    lead = start_time - max(state.stamp for state in states)
    starts = np.array([states[k].position + lead * states[k].velocity for k in flying]).reshape(-1, 3)
    parked = [TimedPath(np.repeat(scenario.goals[k:k + 1], 2, axis=0), np.array([0.0, PARKED_UNTIL]))
              for k in range(len(states)) if k not in flying]
    taken = replace(planning, uav_ids=scenario.uav_ids[flying], starts=starts, goals=scenario.goals[flying])
    return PlanInputs(taken, starts, parked, [int(scenario.uav_ids[k]) for k in flying],
                      other_ids=[int(scenario.uav_ids[k]) for k in range(len(states)) if k not in flying])


def kept_infeasible(result: PlanResult) -> tuple[int, ...]:
    """The replanned UAVs whose new path is infeasible: :func:`merged_plan` keeps their previous path."""
    assert result.plan is not None
    return tuple(uav_id for uav_id, uav in zip(result.job.replanned, result.plan.uavs, strict=True)
                 if not uav.cost.feasible)


def merged_plan(previous: SwarmPlan, result: PlanResult) -> SwarmPlan:
    """The current plan with the replanned UAVs' new paths (the others keep theirs); a UAV whose new path
    is infeasible keeps its previous one too (:func:`kept_infeasible`; the safety filter flies either)."""
    assert result.plan is not None
    kept = set(kept_infeasible(result))
    fresh = {uav_id: uav for uav_id, uav in zip(result.job.replanned, result.plan.uavs, strict=True)
             if uav_id not in kept}
    return replace(previous, uavs=tuple(fresh.get(uav.uav_id, uav) for uav in previous.uavs),
                   start_time=result.job.start_time, wall_time=result.wall, method=result.job.algorithm)

"""Prioritized swarm planning (the paper's indexing technique, §2.3.3).

The UAVs are planned one after the other in the scenario's order (leader first, then the
followers by index). Each UAV's path is optimized alone (one swarm optimizer run, decision vector
of its K free waypoints, see encoding.py) against the terrain, the obstacles and the timed paths
of the UAVs planned before it, which are moving obstacles at the same times (timing.py). The
swarm fitness is F = sum of the per-UAV fitness values (Eq. 3).

Each waypoint is searched within a corridor of ``corridor`` (1) x the UAV's start-goal distance
around its point on the straight line (x and y, inside the flying range): the search box of a UAV
does not grow with the world a large swarm needs (measured at 200 UAVs, issue #24, docs/results-
planning.md); on the paper scenarios the corridor covers the whole range (plans bit-identical).

Replanning passes the UAVs' current positions as ``starts``, the current time as
``start_time`` and the obstacles predicted from the latest observation as ``dynamic_obstacles``.
Every UAV gets its own random generator spawned from ``seed``, so a plan is reproducible.
The per-iteration objective history of the best path is recorded from the optimizer's callback
using the breakdown cached by the objective's (single, vectorized) evaluation of each iteration.

Defaults, measured on both paper scenarios (10-degree climb limit, this 2-core machine):
``encoding="line"`` (waypoints as offsets from the straight line, encoding.py) leaves PSO exactly
unchanged (PSO is translation and scale invariant) and lowers the mean swarm fitness over seeds
0-9 of VPPSO from 256.6 to 254.5 (scenario 1) and 281.2 to 266.1 (scenario 2) and of FO-VPPSO from
256.0 to 254.1 and 278.4 to 256.0, FO-VPPSO's feasible fraction on scenario 2 going from 0.5 to
1.0; the plain ``"waypoints"`` encoding stays available. K = 3 free waypoints (6 seeds, scenario
2): FO-VPPSO feasible in 6/6 plans against 5/6 with K = 4 and 4/6 with K = 5, PSO 4/6, 3/6, 1/6,
at the lowest cost. 40 particles x 150 iterations per UAV: a 9-UAV plan takes 2.4-3.3 s of CPU
(all algorithms, both scenarios); feasible plans: scenario 1 10/10 seeds for every algorithm,
scenario 2 FO-VPPSO 10/10, PSO 6/10, VPPSO 4/10 (results/campaign_s1, campaign_s2).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swarm_planner.mission.diagnosis import diagnose
from swarm_planner.mission.encoding import ENCODINGS, WaypointEncoding
from swarm_planner.mission.evaluation import MissionContext, PathCost, evaluate_paths
from swarm_planner.mission.repair import (
    MAX_ATTEMPTS,
    MIN_REPAIR_ITERATIONS,
    RepairReport,
    graded_score,
    repair,
    terrain_seed,
)
from swarm_planner.mission.timing import TimedPath
from swarm_planner.optim import METHODS, IterationInfo, minimize
from world_sim.obstacles import DynamicObstacles
from world_sim.scenario import Scenario

DEFAULT_WAYPOINTS = 3
DEFAULT_PARTICLES = 40
DEFAULT_ITERATIONS = 150
DEFAULT_CORRIDOR = 1.0  # search corridor half-width / start-goal distance (a wider detour costs > 1.2x the route)
DEFAULT_ATTEMPTS = 1  # optimizer runs per UAV in the priority pass (the repair phase does the rest)
DEFAULT_REPAIR_BUDGET = 1.0  # repair evaluations at most, as a multiple of the priority pass's
REPAIR_STREAM = 24  # the repair's generators: default_rng([seed, REPAIR_STREAM, UAV index, attempt])

Progress = Callable[[int, IterationInfo, PathCost], None]


@dataclass(frozen=True)
class ConvergenceHistory:
    """Per-iteration values (nit,) of the best path found so far by one UAV's optimizer run."""

    fitness: NDArray[np.float64]
    f_le: NDArray[np.float64]
    f_tr: NDArray[np.float64]
    f_co: NDArray[np.float64]
    constraint_penalty: NDArray[np.float64]
    beta: NDArray[np.float64]  # fractional order used in each iteration (1 for PSO/VPPSO)


@dataclass(frozen=True)
class UavPlan:
    """One UAV's planned path with its cost breakdown, feasibility report and convergence."""

    uav_id: int
    waypoints: NDArray[np.float64]  # (K + 2, 3) m, start and goal included
    times: NDArray[np.float64]  # (K + 2,) s, planned passing times
    cost: PathCost
    history: ConvergenceHistory
    nit: int
    nfev: int
    wall_time: float  # s

    @property
    def feasible(self) -> bool:
        return self.cost.feasible


@dataclass(frozen=True)
class SwarmPlan:
    """A swarm plan: one UavPlan per UAV in planning (priority) order."""

    scenario: str
    method: str
    seed: int
    n_waypoints: int
    n_particles: int
    max_iter: int
    start_time: float  # s
    cruise_speed: float  # m/s
    uavs: tuple[UavPlan, ...]
    wall_time: float  # s, the whole plan
    repair: RepairReport | None = None  # None: no repair ran (the priority pass was feasible, or it was off)

    @property
    def uav_ids(self) -> NDArray[np.int64]:
        return np.array([uav.uav_id for uav in self.uavs], dtype=np.int64)

    @property
    def waypoints(self) -> NDArray[np.float64]:
        """(N, K + 2, 3) m."""
        return np.stack([uav.waypoints for uav in self.uavs])

    @property
    def times(self) -> NDArray[np.float64]:
        """(N, K + 2) s."""
        return np.stack([uav.times for uav in self.uavs])

    @property
    def total_fitness(self) -> float:
        """Eq. (3): swarm fitness F, the sum of the UAVs' fitness values (constraint penalties included)."""
        return float(sum(uav.cost.fitness for uav in self.uavs))

    @property
    def feasible(self) -> bool:
        return all(uav.feasible for uav in self.uavs)

    def total(self, name: str) -> float:
        """Sum over the UAVs of one PathCost field (e.g. "length", "f_tr", "f_co")."""
        return float(sum(getattr(uav.cost, name) for uav in self.uavs))

    def summary(self) -> dict[str, Any]:
        """JSON-ready digest: settings, totals and per-UAV waypoints, times and costs."""
        return {
            "scenario": self.scenario, "method": self.method, "seed": self.seed,
            "n_waypoints": self.n_waypoints, "n_particles": self.n_particles, "max_iter": self.max_iter,
            "start_time": self.start_time, "cruise_speed": self.cruise_speed, "wall_time": self.wall_time,
            "total_fitness": self.total_fitness, "total_length_m": self.total("length"),
            "feasible": self.feasible, "repair": None if self.repair is None else self.repair.as_dict(),
            "uavs": [{"uav_id": uav.uav_id, "waypoints": uav.waypoints.tolist(), "times": uav.times.tolist(),
                      "wall_time": uav.wall_time, **uav.cost.as_dict()} for uav in self.uavs],
        }


class _Tracker:
    """Objective wrapper: one vectorized evaluation per call, remembering the best breakdown seen."""

    def __init__(self, encoding: WaypointEncoding, context: MissionContext, graded: bool = False) -> None:
        self.encoding, self.context, self.graded = encoding, context, graded
        self.best_x: NDArray[np.float64] | None = None
        self.best_cost: PathCost | None = None
        self.best_score = np.inf
        self.rows: dict[str, list[float]] = {name: [] for name in
                                             ("fitness", "f_le", "f_tr", "f_co", "constraint_penalty", "beta")}

    def evaluate(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The objective: the fitness (Eq. 3 + penalties), or the repair's graded score."""
        breakdown = evaluate_paths(self.encoding.decode(x), self.context)
        scores = graded_score(breakdown, self.context) if self.graded else breakdown.fitness
        best = int(np.argmin(scores))
        if self.best_cost is None or scores[best] < self.best_score:
            self.best_x, self.best_cost, self.best_score = np.array(x[best]), breakdown.path(best), scores[best]
        return cast(NDArray[np.float64], scores)

    def cost_of(self, x: NDArray[np.float64]) -> PathCost:
        """Breakdown of the optimizer's best position (cached unless it is not the best evaluated)."""
        if self.best_x is not None and np.array_equal(x, self.best_x):
            assert self.best_cost is not None  # set together with best_x
            return self.best_cost
        return evaluate_paths(self.encoding.decode(x[None]), self.context).path(0)

    def record(self, info: IterationInfo) -> PathCost:
        cost = self.cost_of(info.best_x)
        for name in ("fitness", "f_le", "f_tr", "f_co", "constraint_penalty"):
            self.rows[name].append(getattr(cost, name))
        self.rows["beta"].append(float(info.beta))  # a float: minimize runs one trial
        return cost

    def history(self) -> ConvergenceHistory:
        return ConvergenceHistory(**{f.name: np.array(self.rows[f.name]) for f in fields(ConvergenceHistory)})


LEG_SHARE = 0.8  # a raised K's legs span at most this share of the leg-length limit on the straight line


def waypoints_needed(starts: NDArray[np.float64], goals: NDArray[np.float64], n_waypoints: int,
                     leg_max: float) -> int:
    """K for a plan: ``n_waypoints``, raised (for every UAV: one K per plan) where the longest start-goal
    distance needs more than K + 1 legs of LEG_SHARE x the leg-length limit, i.e. where Eq. (8) could hold
    on no path with K waypoints (measured: crossing:100:30:0's longest routes, 125 km against 30 km legs,
    left its 6 longest infeasible after 543k repair evaluations)."""
    longest = float(np.linalg.norm(goals - starts, axis=1).max(initial=0.0))
    return max(int(n_waypoints), math.ceil(longest / (LEG_SHARE * leg_max)) - 1)


STRAIGHT = "straight"  # the baseline planner: no optimizer
PLANNERS = (*METHODS, STRAIGHT)  # every value of plan_swarm's ``method``


def _optimize(tracker: _Tracker, method: str, rng: np.random.Generator, *, n_particles: int, max_iter: int,
              attempts: int, options: Mapping[str, Any] | None, x0: NDArray | None,
              callback: Callable[[IterationInfo], Any] | None) -> tuple[NDArray[np.float64], int, int]:
    """Up to ``attempts`` optimizer runs (a fresh generator after the first) until the best path is feasible."""
    nit = nfev = 0
    for attempt in range(attempts):  # a fresh run (same tracker: the best over all runs wins)
        result = minimize(tracker.evaluate, tracker.encoding.bounds, method=method, n_particles=n_particles,
                          max_iter=max_iter, rng=rng.spawn(1)[0] if attempt else rng, callback=callback,
                          options=options, x0=x0)
        nit, nfev = nit + result.nit, nfev + result.nfev
        assert tracker.best_cost is not None  # minimize evaluated
        if tracker.best_cost.feasible:
            break
    assert tracker.best_x is not None
    return tracker.best_x, nit, nfev


def plan_swarm(
    scenario: Scenario,
    *,
    method: str = "fovppso",
    seed: int = 0,
    n_waypoints: int = DEFAULT_WAYPOINTS,
    n_particles: int = DEFAULT_PARTICLES,
    max_iter: int = DEFAULT_ITERATIONS,
    starts: ArrayLike | None = None,
    start_time: float = 0.0,
    dynamic_obstacles: DynamicObstacles | None = None,
    progress: Progress | None = None,
    options: Mapping[str, Any] | None = None,
    encoding: str = "line",
    others: Sequence[TimedPath] = (),
    attempts: int = DEFAULT_ATTEMPTS,
    initial_paths: Sequence[ArrayLike] | None = None,
    other_ids: Sequence[int] | None = None,
    repair_budget: float = DEFAULT_REPAIR_BUDGET,
    corridor: float | None = DEFAULT_CORRIDOR,
) -> SwarmPlan:
    """Plan every UAV of ``scenario`` in priority order with one optimizer run each.

    Args:
        scenario: the world, UAVs and cost parameters.
        method: an optimizer of swarm_planner.optim.METHODS ("fovppso", "vppso", "pso", "fopso") or "straight".
        seed: seed of the random generators (one spawned per UAV).
        n_waypoints: K free waypoints per path (raised where the routes need more legs: waypoints_needed).
        n_particles, max_iter: optimizer budget per UAV.
        starts: (N, 3) m start positions overriding the scenario's (replanning from the air).
        start_time: s, departure time of the paths (replanning).
        dynamic_obstacles: overrides the scenario's dynamic obstacles (e.g. a prediction).
        progress: called as progress(uav_id, info, best_path_cost) after every iteration.
        options: optimizer options passed to swarm_planner.optim.minimize.
        attempts: optimizer runs per UAV at most; a UAV whose best path is infeasible is planned
            again with a fresh generator (the best path over its runs is kept).
        others: timed paths of UAVs that are not planned here (they keep their plans) and that every
            planned UAV must avoid, like the higher-priority ones (partial replanning).
        initial_paths: per planned UAV a polyline (m, 3) from its start towards its goal, e.g. its
            current path when replanning; the swarm is seeded with one particle on it (warm start).
        other_ids: the UAV id of each of ``others`` (for the diagnosis; default -1).
        repair_budget: objective evaluations of the repair phase (repair.py) at most, as a multiple of
            the priority pass's; 0: no repair. Only a plan with an infeasible UAV is repaired.
        corridor: each waypoint is searched within corridor x the UAV's start-goal distance (in x and y)
            of its point on the straight line, inside the flying range (None: the whole range).

    ``method="straight"`` is the baseline without optimization: evenly spaced waypoints on the
    straight start-goal line, evaluated with the same cost model.
    """
    starts = scenario.starts if starts is None else np.asarray(starts, dtype=float)
    if starts.shape != scenario.starts.shape:
        raise ValueError(f"starts must have shape {scenario.starts.shape}, got {starts.shape}")
    if initial_paths is not None and len(initial_paths) != scenario.n_uavs:
        raise ValueError(f"initial_paths must hold one polyline per UAV ({scenario.n_uavs}), got {len(initial_paths)}")
    n_waypoints = waypoints_needed(starts, scenario.goals, n_waypoints, scenario.constraints.leg_length_max)
    context = MissionContext.from_scenario(scenario, dynamic_obstacles=dynamic_obstacles, start_time=start_time)
    generators = np.random.default_rng(seed).spawn(scenario.n_uavs)
    began = time.perf_counter()
    planned: list[TimedPath] = list(others)
    planned_ids = [-1] * len(others) if other_ids is None else [int(uav) for uav in other_ids]
    coders = [ENCODINGS[encoding](starts[index], scenario.goals[index], n_waypoints, scenario.flying_range, corridor)
              for index in range(scenario.n_uavs)]
    uavs: list[UavPlan] = []
    for index, uav_id in enumerate(scenario.uav_ids.tolist()):
        uav_began = time.perf_counter()
        coder = coders[index]
        x0 = None if initial_paths is None else coder.encode(coder.through(initial_paths[index])[None])
        tracker = _Tracker(coder, context.with_others(planned, planned_ids))

        def callback(info: IterationInfo, tracker: _Tracker = tracker, uav_id: int = uav_id) -> None:
            cost = tracker.record(info)
            if progress is not None:
                progress(uav_id, info, cost)

        if method == STRAIGHT:
            best_x = coder.encode(coder.straight()[None])[0]
            tracker.evaluate(best_x[None])
            nit, nfev = 0, 1
        else:
            best_x, nit, nfev = _optimize(tracker, method, generators[index], n_particles=n_particles,
                                          max_iter=max_iter, attempts=attempts, options=options, x0=x0,
                                          callback=callback)
        waypoints = coder.decode(best_x[None])[0]
        timed = context.timed(waypoints)
        cost = tracker.cost_of(best_x)
        if not cost.feasible:
            cost = replace(cost, violations=diagnose(waypoints, tracker.context, planned_ids))
        uavs.append(UavPlan(uav_id, waypoints, timed.times, cost, tracker.history(),
                            nit, nfev, time.perf_counter() - uav_began))
        planned.append(timed)
        planned_ids.append(int(uav_id))
    report = None
    if repair_budget > 0 and method != STRAIGHT and not all(uav.feasible for uav in uavs):
        settings = _RepairSettings(method, n_particles, max_iter, options, coders, seed)
        uavs, report = _repair(uavs, context, list(others), planned_ids[:len(others)], settings,
                               int(repair_budget * sum(uav.nfev for uav in uavs)))
    return SwarmPlan(scenario.name, method, int(seed), n_waypoints, n_particles, max_iter, float(start_time),
                     scenario.cruise_speed, tuple(uavs), time.perf_counter() - began, report)


@dataclass(frozen=True)
class _RepairSettings:
    method: str
    n_particles: int
    max_iter: int
    options: Mapping[str, Any] | None
    coders: Sequence[WaypointEncoding]
    seed: int


def _repair(uavs: list[UavPlan], context: MissionContext, fixed: list[TimedPath], fixed_ids: list[int],
            settings: _RepairSettings, budget: int) -> tuple[list[UavPlan], RepairReport]:
    """The repair phase (repair.py) on the priority pass's plans; the repaired UAVs' plans replaced."""
    ids = [uav.uav_id for uav in uavs]
    spent: dict[int, tuple[int, int]] = {}  # per UAV index: the repair runs' iterations and evaluations

    timed: dict[tuple[int, float], tuple[NDArray[np.float64], TimedPath]] = {}  # by (id(path), delay): timed once

    def timed_path(path: NDArray[np.float64], delay: float) -> TimedPath:
        known = timed.get((id(path), delay))
        if known is None or known[0] is not path:
            known = timed[(id(path), delay)] = (path, replace(context, departure_delay=delay).timed(path))
        return known[1]

    def judged(index: int, paths: Sequence[NDArray[np.float64]], delays: Sequence[float]) -> MissionContext:
        rest = [timed_path(path, delays[k]) for k, path in enumerate(paths) if k != index]
        around = context.with_others(fixed + rest, fixed_ids + [uav for k, uav in enumerate(ids) if k != index])
        return replace(around, departure_delay=delays[index])

    def judge(index: int, paths: Sequence[NDArray[np.float64]], delays: Sequence[float]) -> PathCost:
        around = judged(index, paths, delays)
        cost = evaluate_paths(paths[index][None], around).path(0)
        return cost if cost.feasible else replace(cost, violations=diagnose(paths[index], around,
                                                                             around.other_ids))

    def replan(index: int, paths: Sequence[NDArray[np.float64]], delays: Sequence[float],
               attempt: int) -> tuple[NDArray[np.float64], int]:
        coder, around = settings.coders[index], judged(index, paths, delays)
        tracker = _Tracker(coder, around, graded=True)
        seeds = coder.encode(np.stack([coder.through(paths[index]),
                                       terrain_seed(coder.start, coder.goal, coder.n_waypoints, around)]))
        rng = np.random.default_rng([settings.seed, REPAIR_STREAM, index, attempt])
        iterations = max(settings.max_iter, MIN_REPAIR_ITERATIONS) * (1 + attempt % MAX_ATTEMPTS)
        best_x, nit, nfev = _optimize(tracker, settings.method, rng, n_particles=settings.n_particles,
                                      max_iter=iterations, attempts=1,
                                      options=settings.options, x0=seeds, callback=None)
        done = spent.get(index, (0, 0))
        spent[index] = (done[0] + nit, done[1] + nfev)
        return coder.decode(best_x[None])[0], nfev

    start = time.perf_counter()
    paths, costs, report = repair([uav.waypoints for uav in uavs], ids, judge, replan,
                                  lambda cost: float(graded_score(cost, context)), budget, context.cruise_speed)
    share = (time.perf_counter() - start) / max(len(uavs), 1)
    repaired = []
    for index, uav in enumerate(uavs):  # the history stays the priority pass's: the optimizer's convergence
        nit, nfev = spent.get(index, (0, 0))
        flown = replace(context, departure_delay=report.departure_delays[index]).timed(paths[index])
        repaired.append(UavPlan(uav.uav_id, paths[index], flown.times, costs[index],
                                uav.history, uav.nit + nit, uav.nfev + nfev, uav.wall_time + share))
    return repaired, report

"""Prioritized swarm planning (the paper's indexing technique, §2.3.3).

The UAVs are planned one after the other in the scenario's order (leader first, then the
followers by index). Each UAV's path is optimized alone (one swarm optimizer run, decision vector
of its K free waypoints, see encoding.py) against the terrain, the obstacles and the timed paths
of the UAVs planned before it, which are moving obstacles at the same times (timing.py). The
swarm fitness is F = sum of the per-UAV fitness values (Eq. 3).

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

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swarm_planner.mission.encoding import ENCODINGS, WaypointEncoding
from swarm_planner.mission.evaluation import MissionContext, PathCost, evaluate_paths
from swarm_planner.mission.timing import TimedPath
from swarm_planner.optim import METHODS, IterationInfo, minimize
from world_sim.obstacles import DynamicObstacles
from world_sim.scenario import Scenario

DEFAULT_WAYPOINTS = 3
DEFAULT_PARTICLES = 40
DEFAULT_ITERATIONS = 150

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
            "feasible": self.feasible,
            "uavs": [{"uav_id": uav.uav_id, "waypoints": uav.waypoints.tolist(), "times": uav.times.tolist(),
                      "wall_time": uav.wall_time, **uav.cost.as_dict()} for uav in self.uavs],
        }


class _Tracker:
    """Objective wrapper: one vectorized evaluation per call, remembering the best breakdown seen."""

    def __init__(self, encoding: WaypointEncoding, context: MissionContext) -> None:
        self.encoding, self.context = encoding, context
        self.best_x: NDArray[np.float64] | None = None
        self.best_cost: PathCost | None = None
        self.rows: dict[str, list[float]] = {name: [] for name in
                                             ("fitness", "f_le", "f_tr", "f_co", "constraint_penalty", "beta")}

    def evaluate(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        breakdown = evaluate_paths(self.encoding.decode(x), self.context)
        best = int(np.argmin(breakdown.fitness))
        if self.best_cost is None or breakdown.fitness[best] < self.best_cost.fitness:
            self.best_x, self.best_cost = np.array(x[best]), breakdown.path(best)
        return breakdown.fitness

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


STRAIGHT = "straight"  # the baseline planner: no optimizer
PLANNERS = (*METHODS, STRAIGHT)  # every value of plan_swarm's ``method``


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
    attempts: int = 1,
    initial_paths: Sequence[ArrayLike] | None = None,
) -> SwarmPlan:
    """Plan every UAV of ``scenario`` in priority order with one optimizer run each.

    Args:
        scenario: the world, UAVs and cost parameters.
        method: an optimizer of swarm_planner.optim.METHODS ("fovppso", "vppso", "pso", "fopso") or "straight".
        seed: seed of the random generators (one spawned per UAV).
        n_waypoints: K free waypoints per path.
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

    ``method="straight"`` is the baseline without optimization: evenly spaced waypoints on the
    straight start-goal line, evaluated with the same cost model.
    """
    starts = scenario.starts if starts is None else np.asarray(starts, dtype=float)
    if starts.shape != scenario.starts.shape:
        raise ValueError(f"starts must have shape {scenario.starts.shape}, got {starts.shape}")
    if initial_paths is not None and len(initial_paths) != scenario.n_uavs:
        raise ValueError(f"initial_paths must hold one polyline per UAV ({scenario.n_uavs}), got {len(initial_paths)}")
    context = MissionContext.from_scenario(scenario, dynamic_obstacles=dynamic_obstacles, start_time=start_time)
    generators = np.random.default_rng(seed).spawn(scenario.n_uavs)
    began = time.perf_counter()
    planned: list[TimedPath] = list(others)
    uavs: list[UavPlan] = []
    for index, uav_id in enumerate(scenario.uav_ids.tolist()):
        uav_began = time.perf_counter()
        coder = ENCODINGS[encoding](starts[index], scenario.goals[index], n_waypoints, scenario.flying_range)
        x0 = None if initial_paths is None else coder.encode(coder.through(initial_paths[index])[None])
        tracker = _Tracker(coder, context.with_others(planned))

        def callback(info: IterationInfo, tracker: _Tracker = tracker, uav_id: int = uav_id) -> None:
            cost = tracker.record(info)
            if progress is not None:
                progress(uav_id, info, cost)

        if method == STRAIGHT:
            best_x = coder.encode(coder.straight()[None])[0]
            tracker.evaluate(best_x[None])
            nit, nfev = 0, 1
        else:
            nit = nfev = 0
            for attempt in range(attempts):  # a fresh run (same tracker: the best over all runs wins)
                result = minimize(tracker.evaluate, coder.bounds, method=method, n_particles=n_particles,
                                  max_iter=max_iter, rng=generators[index].spawn(1)[0] if attempt else
                                  generators[index], callback=callback, options=options, x0=x0)
                nit, nfev = nit + result.nit, nfev + result.nfev
                assert tracker.best_x is not None and tracker.best_cost is not None  # minimize evaluated
                best_x = tracker.best_x
                if tracker.best_cost.feasible:
                    break
        waypoints = coder.decode(best_x[None])[0]
        timed = context.timed(waypoints)
        uavs.append(UavPlan(uav_id, waypoints, timed.times, tracker.cost_of(best_x), tracker.history(),
                            nit, nfev, time.perf_counter() - uav_began))
        planned.append(timed)
    return SwarmPlan(scenario.name, method, int(seed), n_waypoints, n_particles, max_iter, float(start_time),
                     scenario.cruise_speed, tuple(uavs), time.perf_counter() - began)

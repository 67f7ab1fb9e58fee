"""Conflict repair after the priority pass (issue #24): infeasible UAVs are re-planned against every
other UAV's path, with the levers that the measurements kept, inside an evaluation budget.

Fixed-order prioritized planning is incomplete (Čáp et al., IEEE T-ASE 2015): a UAV planned late
may find no feasible path among the paths fixed before it, and stays infeasible. The repair works
on the whole plan instead (in the spirit of MAPF-LNS2, Li et al. AAAI 2022, which re-plans the
conflicting part, and PBS, Ma et al. AAAI 2019, which searches over who yields to whom):

1. Every planned UAV is judged against *all* the others (and the fixed ``others`` of a partial
   replan), not only the higher-priority ones; the infeasible ones are queued in priority order.
2. A queued UAV infeasible through separation alone first tries a **departure delay**
   (:meth:`_Repair.delay`): it or a UAV it conflicts with departs later by the smallest step of
   ``DEPARTURE_DELAYS`` that leaves both feasible, flown at 0.7 x the cruise speed from its start
   until it is made up (world_sim.timed_path.waypoint_times: a fixed wing cannot wait at its start).
   No detour, one evaluation per delay tried.
3. Else it is re-planned (attempt a = 0, 1, 2, ...): a fresh generator (seeded from the plan
   seed, the UAV and a), warm starts from its current path and from a terrain-clearing seed
   (:func:`terrain_seed`), (1 + a) x the priority pass's iterations (at least 50), and a *graded*,
   feasibility-first objective (:func:`graded_score`): the paper's fitness plus 10^6 x (the
   violation count + the depth below the required terrain clearance / 100 m + the intrusion into
   d_safe / d_safe). Eq. 5's epsilon and Eq. 7's counts are flat (a path deep in a mountain costs
   what a grazing one costs: no direction out), and the paper's penalties are small against f_LE
   when a scenario's length unit is small. The new path is kept when its score is lower.
4. If the UAV is still infeasible because of another UAV, that UAV yields (PBS-style: the pair's
   priority is swapped): it is re-planned against everyone, the blocked UAV's path fixed, and its
   new path kept only if it is feasible itself.
5. After every kept change all the other UAVs are judged again (one UAV's check of a pair is not
   the other's: its own take-off zone is exempt); new conflicts are queued. It stops when no UAV
   is infeasible, every attempt is spent, or the objective evaluations reach the budget (a count,
   never wall time: plans stay reproducible; no run starts beyond it, the last may end past it).
   Every UAV of the final plan is judged again.

Levers measured on a 30-UAV scenario of the generator before issue #24 (seed 0, f_LE in m, 14 of
30 UAVs infeasible, all through the terrain), each infeasible UAV re-planned once against all the
others (FO-VPPSO, 40 x 150): a fresh generator alone repaired 1 of 14, 5 waypoints instead of 3
none, 7 waypoints with the terrain seed none, twice the iterations 1, the terrain seed 3, the
graded objective with a warm start 6 (its first form: fitness + P_tr x depth / 100 m + P_co x
intrusion / d_safe). That form could not separate the crossing pattern with f_LE in m (all 30 UAVs
infeasible before and after, 187k evaluations), where a detour costs more than the penalties: hence
feasibility first (docs/results-planning.md). Kept: the graded objective, both warm starts, growing
iterations, giving way; not kept: more waypoints (the plan keeps one K for every UAV). The whole
phase took that plan from 16/30 to 24/30 feasible UAVs; the 6 left need a climb steeper than the
limit on the straight track out of their start (a peak in the climb cone), which the generator now
excludes. A plan whose priority pass is feasible is not touched (bit-identical to no repair).
The delay (issue #24, docs/results-planning.md) repairs the climb-out conflicts of line neighbours
that detours could not separate (FO-VPPSO line:30:50:8 UAV 24, 131.9 m inside d_safe after 42k
repair evaluations; PSO's line misses).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarm_planner.mission.evaluation import CostBreakdown, MissionContext, PathCost
from world_sim.timed_path import max_departure_delay

TERRAIN_DEPTH_UNIT = 100.0  # m of depth below the required clearance that weigh as one violation
FEASIBILITY_FIRST = 1e6  # weight of the infeasibility in the repair's objective: above any fitness
MAX_ATTEMPTS = 3  # repair runs per UAV (its own), besides the runs in which it yields to another
MIN_REPAIR_ITERATIONS = 50  # a repair run's iterations: (1 + attempt) x max(the pass's, this)
DEPARTURE_DELAYS = (5.0, 10.0, 20.0, 30.0, 45.0, 60.0, 90.0)  # s, the delay lever's steps (added to a UAV's own)


def graded_score(cost: CostBreakdown | PathCost, context: MissionContext) -> Any:
    """The repair's objective, feasibility first: fitness + 10^6 x (violation count + terrain depth / 100 m
    + intrusion into d_safe / d_safe); 0 infeasibility: the paper's fitness itself."""
    intrusion = np.maximum(context.safety.uav - np.asarray(cost.min_uav_separation), 0.0) / context.safety.uav
    counts = (np.asarray(cost.static_violations) + np.asarray(cost.dynamic_violations) + np.asarray(cost.uav_violations)
              + np.asarray(cost.constraint_violations) + np.asarray(cost.through_terrain, dtype=float))
    return cost.fitness + FEASIBILITY_FIRST * (counts + np.asarray(cost.terrain_depth) / TERRAIN_DEPTH_UNIT + intrusion)


def terrain_seed(start: NDArray[np.float64], goal: NDArray[np.float64], n_waypoints: int,
                 context: MissionContext, samples: int = 400) -> NDArray[np.float64]:
    """A path (K + 2, 3) on the straight ground track whose waypoints ride over the terrain.

    The clearance needed along the track (terrain + safety.terrain + 100 m outside the take-off and
    landing zones) is spread at 0.9 x the climb limit (the lowest altitude profile that a climb-limited
    flight can hold above it), each waypoint takes the highest value over its two legs (so the
    straight legs between waypoints stay above the profile), capped at the altitude limit.
    """
    fractions = np.linspace(0.0, 1.0, samples)
    track = start + fractions[:, None] * (goal - start)
    along = np.linalg.norm(goal[:2] - start[:2]) * fractions
    zone = (along <= context.safety.takeoff_radius) | (along[-1] - along <= context.safety.takeoff_radius)
    needed = context.terrain.height(track[:, 0], track[:, 1]) + np.where(zone, 0.0, context.safety.terrain + 100.0)
    slope = 0.9 * np.tan(context.constraints.max_climb_angle)
    profile = np.max(needed[None] - slope * np.abs(along[:, None] - along[None]), axis=1)
    marks = np.linspace(0.0, 1.0, n_waypoints + 2)
    windows = (fractions[None] >= marks[:-2, None]) & (fractions[None] <= marks[2:, None])  # (K, samples)
    heights = np.where(windows, np.maximum(profile, track[:, 2])[None], -np.inf).max(axis=1)
    waypoints = start + marks[1:-1, None] * (goal - start)
    waypoints[:, 2] = np.minimum(heights, context.constraints.max_altitude)
    return np.vstack([start, waypoints, goal])


@dataclass(frozen=True)
class RepairStep:
    """One repair run: which UAV, why (``own``: it was infeasible; ``yield``: for ``for_uav``; ``delay``:
    it departs later, for ``for_uav`` or itself), the attempt, its objective evaluations, whether its path
    (or delay) was kept, the UAV's feasibility after and its departure delay (s) after."""

    uav_id: int
    reason: str
    for_uav: int
    attempt: int
    evaluations: int
    kept: bool
    feasible: bool
    departure_delay: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class RepairReport:
    """What the repair phase did: its budget and use (objective evaluations), the UAVs infeasible before
    (against every other UAV) and after, and every run."""

    budget: int
    evaluations: int
    infeasible_before: tuple[int, ...]
    infeasible_after: tuple[int, ...]
    steps: tuple[RepairStep, ...]
    departure_delays: tuple[float, ...] = ()  # s, per UAV (priority order) of the repaired plan

    def as_dict(self) -> dict[str, Any]:
        return {"budget": self.budget, "evaluations": self.evaluations,
                "infeasible_before": list(self.infeasible_before), "infeasible_after": list(self.infeasible_after),
                "departure_delays": list(self.departure_delays), "steps": [step.as_dict() for step in self.steps]}


Paths = Sequence[NDArray[np.float64]]
Judge = Callable[[int, Paths, Sequence[float]], PathCost]  # (index, every path, every delay) -> its cost
Replan = Callable[[int, Paths, Sequence[float], int], tuple[NDArray[np.float64], int]]  # -> (path, nfev)
Score = Callable[[PathCost], float]


class _Repair:
    """The state of one repair (see :func:`repair`)."""

    def __init__(self, paths: Paths, ids: Sequence[int], judge: Judge, replan: Replan,
                 score: Score, budget: int, cruise_speed: float) -> None:
        self.paths, self.ids, self.budget, self.cruise_speed = list(paths), ids, budget, cruise_speed
        self.judge, self.replan, self.score = judge, replan, score
        self.index_of = {int(uav): k for k, uav in enumerate(ids)}
        self.delays = [0.0] * len(self.paths)
        self.costs = [judge(k, self.paths, self.delays) for k in range(len(self.paths))]
        self.queue = deque(k for k, cost in enumerate(self.costs) if not cost.feasible)
        self.attempts, self.yields, self.delay_tries = ([0] * len(self.paths) for _ in range(3))
        self.used = 0
        self.steps: list[RepairStep] = []

    def infeasible(self) -> tuple[int, ...]:
        return tuple(int(self.ids[k]) for k, cost in enumerate(self.costs) if not cost.feasible)

    def partners(self, cost: PathCost) -> set[int]:
        """Indices of the planned UAVs that ``cost``'s diagnosis names in a separation violation."""
        named = {v.other for v in cost.violations if v.kind == "separation"}
        return {self.index_of[uav] for uav in named if uav in self.index_of}

    def rejudge_others(self, changed: set[int]) -> None:
        """Judge every UAV but the ``changed`` ones again and queue the infeasible: one UAV's check of a
        pair is not the other's (a UAV's own take-off zone is exempt), so a changed UAV that is feasible
        may still break another."""
        for k in range(len(self.paths)):
            if k in changed:
                continue
            self.costs[k] = self.judge(k, self.paths, self.delays)
            if not self.costs[k].feasible and k not in self.queue:
                self.queue.append(k)

    def try_path(self, k: int, attempt: int) -> tuple[PathCost, list[NDArray[np.float64]], list[float], int]:
        """A re-planned path for k with its delay (capped to what the new first leg can fly): cost, paths, delays."""
        candidate, evaluations = self.replan(k, self.paths, self.delays, attempt)
        self.used += evaluations
        trial = [*self.paths[:k], candidate, *self.paths[k + 1:]]
        delays = list(self.delays)
        delays[k] = min(delays[k], float(max_departure_delay(candidate, self.cruise_speed)))
        return self.judge(k, trial, delays), trial, delays, evaluations

    def own(self, k: int) -> None:
        """Re-plan infeasible UAV k; keep the path if its graded score is lower."""
        attempt, self.attempts[k] = self.attempts[k], self.attempts[k] + 1
        fresh, trial, delays, evaluations = self.try_path(k, attempt)
        kept = self.score(fresh) < self.score(self.costs[k])
        if kept:
            self.paths, self.delays, self.costs[k] = trial, delays, fresh
            self.rejudge_others({k})
        self.steps.append(RepairStep(int(self.ids[k]), "own", -1, attempt, evaluations, kept, self.costs[k].feasible,
                                     self.delays[k]))

    def give_way(self, partner: int, k: int) -> None:
        """Re-plan ``partner`` around k's path (the pair's priority swapped); keep it only if it is feasible."""
        attempt, self.yields[partner] = MAX_ATTEMPTS + self.yields[partner], self.yields[partner] + 1
        fresh, trial, delays, evaluations = self.try_path(partner, attempt)
        if fresh.feasible:
            self.paths, self.delays, self.costs[partner] = trial, delays, fresh
            self.rejudge_others({partner})
        self.steps.append(RepairStep(int(self.ids[partner]), "yield", int(self.ids[k]), attempt - MAX_ATTEMPTS,
                                     evaluations, fresh.feasible, self.costs[partner].feasible,
                                     self.delays[partner]))

    def delay(self, k: int) -> bool:
        """Delay k or one of its separation partners by the smallest step that leaves both feasible (module
        docstring); True if one was found. Every UAV the delayed one came near before is judged again."""
        candidates = [k, *sorted(self.partners(self.costs[k]))]
        tried = 0
        for step in DEPARTURE_DELAYS:
            for c in candidates:
                delays = list(self.delays)
                delays[c] += step
                if delays[c] > max_departure_delay(self.paths[c], self.cruise_speed):
                    continue
                delayed = self.judge(c, self.paths, delays)
                tried += 1
                if not delayed.feasible:
                    continue
                blocked = delayed if c == k else self.judge(k, self.paths, delays)
                tried += c != k
                if blocked.feasible:
                    self.used += tried
                    self.delays, self.costs[c], self.costs[k] = delays, delayed, blocked
                    self.steps.append(RepairStep(int(self.ids[c]), "delay", int(self.ids[k]), 0, tried, True, True,
                                                 delays[c]))
                    self.rejudge_others({c, k})
                    return True
        self.used += tried
        self.steps.append(RepairStep(int(self.ids[k]), "delay", int(self.ids[k]), 0, tried, False, False,
                                     self.delays[k]))
        return False

    def run(self) -> None:
        while self.queue and self.used < self.budget:
            k = self.queue.popleft()
            if self.costs[k].feasible or self.attempts[k] >= MAX_ATTEMPTS:
                continue
            if (self.delay_tries[k] < MAX_ATTEMPTS and self.costs[k].violations
                    and all(v.kind == "separation" for v in self.costs[k].violations)):
                self.delay_tries[k] += 1
                if self.delay(k):
                    continue
            self.own(k)
            for partner in sorted(self.partners(self.costs[k])) if not self.costs[k].feasible else ():
                if self.used < self.budget and self.yields[partner] < MAX_ATTEMPTS:
                    self.give_way(partner, k)
            if not self.costs[k].feasible and k not in self.queue:
                self.queue.append(k)


def repair(paths: Paths, ids: Sequence[int], judge: Judge, replan: Replan, score: Score,
           budget: int, cruise_speed: float) -> tuple[list[NDArray[np.float64]], list[PathCost], RepairReport]:
    """Repair the plan ``paths`` (in priority order, UAV ``ids``) as the module docstring describes.

    ``judge(i, paths, delays)``: UAV i's cost against every other path, each flown with its departure
    delay (its diagnosis filled when infeasible); ``replan(i, paths, delays, attempt)``: a new path for
    UAV i and the evaluations it took (attempts >= MAX_ATTEMPTS are its runs giving way to another
    UAV). Returns the paths, every UAV's final cost and the report (with the departure delays).
    """
    state = _Repair(paths, ids, judge, replan, score, budget, cruise_speed)
    before = state.infeasible()
    state.run()
    state.costs = [judge(k, state.paths, state.delays) for k in range(len(state.paths))]  # every UAV judged again
    return state.paths, state.costs, RepairReport(int(budget), state.used, before, state.infeasible(),
                                                  tuple(state.steps), tuple(state.delays))

"""When the planner plans, from what, and what it tells the world: the planner node's decisions.

Pure (no ROS, no clock of its own): the node feeds it the heard states, the obstacle observations,
replan requests and the worker's results, with simulated and wall times as plain seconds, and acts on
its answers (a :class:`PlanJob` to start, a :class:`Sync` to publish, log lines through ``log``).

* **Requests** (first plan, threat, service) queue up; while a job is out they are merged: the last
  one's reason, departure and observation, the union of their UAVs (every UAV if one asks for all).
* **Start-up**: before any plan exists, a job waits until every UAV's state was heard or
  ``startup_state_wait`` wall seconds passed (the node polls :meth:`ReplanPolicy.next_job` from a wall
  timer while :attr:`ReplanPolicy.waiting_for_states`). States all stamped after t = 0 mean the UAVs
  are airborne (this planner was restarted mid-run): a *takeover* plans every UAV still flying from its
  state instead of the scenario's starts.
* **Threat checks** every ``threat_check_period`` simulated seconds (lockstep: of the observation
  stamps, from the first period on; free: of the state stamps), at least ``min_replan_interval``
  apart when they replan, not while a replan is pending (lockstep) or a job is out (free).
* **Lockstep departure**: a replan decided at observation t_r departs at t0 = t_r + ``replan_latency``,
  at most half the time left until the predicted violation, at least MIN_REPLAN_LEAD. It is announced
  in the answer to that observation (pending plan id and t0); the world does not fly past t0 before
  the plan is out, and an announced replan that will not come (skipped, failed) is withdrawn in a
  new answer. A service request is decided at the next observation, so that the run stays reproducible.
* **Free departure**: t0 = the newest state stamp + the expected planning delay in simulated time
  (measured sim/wall rate x the expected planning wall time, scaled by the share of UAVs and
  iterations of a replan, x ``replan_lead_factor``), at most half the time left until the violation,
  within [MIN_REPLAN_LEAD, MAX_REPLAN_LEAD]; no replan without a state of every UAV within
  STATE_TIMEOUT of each other.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from swarm_planner.mission import SwarmPlan
from swarm_planner.optim import METHODS, parse_options
from swarm_planner.plan_jobs import (
    HeardState,
    PlanInputs,
    PlanJob,
    PlanResult,
    kept_infeasible,
    merged_plan,
    replan_inputs,
    takeover_inputs,
    with_margin,
)
from swarm_planner.threat import threatened_uavs
from world_sim.obstacles import DynamicObstacles
from world_sim.scenario import Scenario

STATE_TIMEOUT = 5.0  # s of simulated time after which a UAV's state is not used for replanning
MIN_REPLAN_LEAD, MAX_REPLAN_LEAD = 5.0, 120.0  # s, bounds of the simulated time a replan starts ahead
RATE_PROBE_PERIOD = 2.0  # wall s over which the sim/wall rate is measured

Threats = Callable[[SwarmPlan, DynamicObstacles, float], tuple[list[int], float]]
Log = Callable[[str, str], None]  # (level: "info" | "warn" | "error", message)


@dataclass(frozen=True)
class Request:
    """A (re)plan asked for: of ``uav_ids`` (None: every UAV); lockstep replans carry their departure
    and the observation they were decided on."""

    reason: str
    uav_ids: tuple[int, ...] | None = None
    departure: float | None = None
    obstacles: DynamicObstacles | None = None


@dataclass(frozen=True)
class Sync:
    """The answer to the world (PlannerSync): the newest plan out and the announced replan, if any."""

    stamp: float  # s: the observation answered (the node answers an observation with its own stamp)
    plan_id: int
    pending: tuple[int, float] | None  # (plan id, departure t0 s)


@dataclass(frozen=True)
class Dispatch:
    """What :meth:`ReplanPolicy.next_job` decided: a job to start and/or an answer to publish."""

    job: PlanJob | None = None
    sync: Sync | None = None


@dataclass(frozen=True)
class Applied:
    """A finished job as the node publishes it: the plan now in force (None: no new plan) and its id."""

    plan: SwarmPlan | None
    plan_id: int
    sync: Sync | None = None  # a withdrawn announcement


def _no_log(level: str, message: str) -> None:
    """The default ``log``: drop the message."""


class ReplanPolicy:
    """The planner's scheduling state and decisions (see the module docstring); times in seconds.

    ``params``: the node's current parameter values by name (read at each decision, so runtime sets
    take effect); ``threats(plan, observed, now)``: the threat test (default: ``threatened_uavs``)."""

    def __init__(self, scenario: Scenario, params: Mapping[str, Any], threats: Threats | None = None,
                 log: Log = _no_log) -> None:
        self.scenario, self.params, self.log = scenario, params, log
        self.planning_scenario = with_margin(scenario, float(params["safety_margin"]))
        self.threats = threats or (lambda plan, observed, now: threatened_uavs(plan, observed, scenario, now))
        self.lockstep = params["stepping"] == "lockstep"
        self.ids = [int(uav_id) for uav_id in scenario.uav_ids]
        self.states: dict[int, HeardState] = {}
        self.observed: DynamicObstacles | None = None
        self.current_plan: SwarmPlan | None = None
        self.plan_id = 0  # id of the newest plan decided
        self.published_plan_id = -1
        self.pending: tuple[int, float] | None = None  # lockstep: the announced replan (plan id, t0)
        self.requests: list[Request] = []
        self.taken: Request | None = None  # the requests being served (waiting for states or on the worker)
        self.running = False  # a job is on the worker
        self.startup_deadline: float | None = None  # wall s
        self.last_plan_wall = 1.0  # s, wall time of the last whole plan
        self.last_threat_replan = -math.inf
        self.threat_time = math.inf  # earliest predicted violation of the current threat
        self.next_threat_check = float(params["threat_check_period"]) if self.lockstep else 0.0
        self.last_observation = -math.inf
        self.replan_requested = False
        self.rate_probe: tuple[float, float] | None = None  # (sim s, wall s)
        self.sim_rate = 1.0
        self.requests.append(Request("initial"))

    # inputs
    def state(self, stamp: float, wall: float, uav_ids: ArrayLike, positions: ArrayLike, velocities: ArrayLike,
              modes: ArrayLike) -> int:
        """States of the UAVs heard at ``stamp`` (simulated s), received at ``wall`` s; the number of rows
        dropped (non-finite or unknown UAV). Free stepping: a threat check if one is due."""
        uav_ids, modes = np.asarray(uav_ids), np.asarray(modes)
        positions, velocities = np.asarray(positions, dtype=float), np.asarray(velocities, dtype=float)
        accepted = np.isfinite(positions).all(axis=1) & np.isfinite(velocities).all(axis=1) & np.isin(uav_ids, self.ids)
        for row in np.flatnonzero(accepted):
            self.states[int(uav_ids[row])] = HeardState(stamp, positions[row].copy(), velocities[row].copy(),
                                                        int(modes[row]))
        if self.rate_probe is None:
            self.rate_probe = (stamp, wall)
        elif wall - self.rate_probe[1] > RATE_PROBE_PERIOD:
            sim0, wall0 = self.rate_probe
            self.sim_rate = max((stamp - sim0) / (wall - wall0), 1e-3)
            self.rate_probe = (stamp, wall)
        if not self.lockstep and self.ids[0] in self.states and stamp >= self.next_threat_check:
            self.next_threat_check = stamp + float(self.params["threat_check_period"])
            self._check_threat(stamp)
        return int(len(accepted) - np.count_nonzero(accepted))

    def observation(self, stamp: float, obstacles: DynamicObstacles | None) -> Sync | None:
        """An obstacle observation at ``stamp`` (``obstacles`` None: malformed or empty, the last one stays).
        Lockstep: the threat check and service replan due at it, and the answer; free: None."""
        if obstacles is not None:
            self.observed = obstacles
        if not self.lockstep:
            return None
        if stamp > self.last_observation:  # (the start-up heartbeat repeats t = 0, where nothing is checked)
            self.last_observation = stamp
            if stamp >= self.next_threat_check and self.current_plan is not None:
                self.next_threat_check = stamp + float(self.params["threat_check_period"])
                self._check_threat(stamp)
            if self.replan_requested and self.pending is None and self.current_plan is not None:
                self.replan_requested = False
                self._announce("service", None, stamp, math.inf)
        return self._sync(stamp)

    def replan_request(self) -> tuple[bool, str]:
        """A replan asked on the service: (accepted, the answer's message)."""
        if self.current_plan is None and self.taken is not None:
            return False, "the initial plan is still being computed"
        if self.lockstep:  # decided at the next obstacle observation
            self.replan_requested = True
        else:
            self.requests.append(Request("service"))
        return True, f"replan queued (next plan_id {self.plan_id + (0 if self.current_plan is None else 1)})"

    @property
    def states_needed(self) -> bool:
        """Whether the node still needs /swarm/states (lockstep drops them once the first plan is out)."""
        return not (self.lockstep and self.current_plan is not None)

    @property
    def waiting_for_states(self) -> bool:
        """A job waits for the start-up states (the node polls :meth:`next_job` on a wall timer)."""
        return self.startup_deadline is not None

    # jobs
    def next_job(self, wall: float) -> Dispatch:
        """The job to start now, if the worker is free and something is requested (see the module docstring)."""
        sync = None
        while not self.running:
            if self.taken is None:
                if not self.requests:
                    break
                self.taken = self._merged()
                if self.current_plan is None:
                    self.startup_deadline = wall + float(self.params["startup_state_wait"])
            if self.startup_deadline is not None:
                if len(self.states) < len(self.ids) and wall < self.startup_deadline:
                    break
                self.startup_deadline = None
            job = self._job(self.taken)
            if job is not None:
                self.running = True
                return Dispatch(job, sync)
            sync = self._end_job() or sync
        return Dispatch(sync=sync)

    def finish(self, result: PlanResult) -> Applied:
        """The worker's result of the running job: the plan now in force (None if it failed)."""
        self.running = False
        job = result.job
        if result.plan is None:
            self.log("error", f"planning ({job.reason}) failed: {result.error}")
            return Applied(None, job.plan_id, self._end_job())
        if job.whole:
            self.current_plan, self.last_plan_wall = result.plan, result.wall
        else:
            assert self.current_plan is not None
            kept = kept_infeasible(result)
            if kept:
                self.log("warn", f"replan {job.plan_id}: UAVs {list(kept)} came out infeasible and keep their "
                                    "previous paths")
            self.current_plan = merged_plan(self.current_plan, result)
        self.threat_time = math.inf
        self.published_plan_id, self.pending = job.plan_id, None
        return Applied(self.current_plan, job.plan_id, self._end_job())

    # decisions
    def _merged(self) -> Request:
        subsets = [request.uav_ids for request in self.requests]
        uav_ids = None if any(ids is None for ids in subsets) else tuple(
            sorted({i for ids in subsets if ids is not None for i in ids}))
        last = self.requests[-1]
        self.requests = []
        return Request(last.reason, uav_ids, last.departure, last.obstacles)

    def _end_job(self) -> Sync | None:
        """The taken requests are served; an announced replan that did not come out is withdrawn."""
        self.taken = None
        if self.pending is not None and self.pending[0] > self.published_plan_id:
            self.pending = None
            return self._sync(self.last_observation)
        return None

    def _sync(self, stamp: float) -> Sync:
        return Sync(stamp, max(self.published_plan_id, 0), self.pending)

    def _check_threat(self, now: float) -> None:
        busy = self.pending is not None if self.lockstep else self.taken is not None
        if (self.current_plan is None or busy or self.observed is None or not self.params["replan_on_threat"]
                or now - self.last_threat_replan < float(self.params["min_replan_interval"])):
            return
        threatened, threat_time = self.threats(self.current_plan, self.observed, now)
        if threatened:
            self.last_threat_replan, self.threat_time = now, threat_time
            self.log("info", f"t={now:.1f} s: moving obstacle threatens UAVs {threatened} from "
                             f"t={threat_time:.1f} s, replanning them")
            if self.lockstep:
                self._announce("threat", threatened, now, threat_time)
            else:
                self.requests.append(Request("threat", tuple(threatened)))

    def _announce(self, reason: str, uav_ids: list[int] | None, now: float, threat_time: float) -> None:
        """Lockstep: a replan decided at ``now``, departing at now + replan_latency (see the module docstring)."""
        lead = min(float(self.params["replan_latency"]), 0.5 * (threat_time - now))
        departure = now + max(lead, MIN_REPLAN_LEAD)
        self.pending = (self.published_plan_id + 1, departure)
        self.requests.append(Request(reason, None if uav_ids is None else tuple(uav_ids), departure, self.observed))

    def _replan_start(self, replanned: list[int]) -> float | None:
        """Free stepping: the departure of a replan of ``replanned`` (None: the UAVs' states are missing or
        too far apart, nobody to replan for)."""
        stamps = [self.states[i].stamp for i in self.ids if i in self.states]
        if len(stamps) < len(self.ids) or max(stamps) - min(stamps) > STATE_TIMEOUT:
            return None
        share = len(replanned) / len(self.ids) * float(self.params["replan_iterations"]) / float(
            self.params["max_iterations"])
        expected_wall = self.last_plan_wall * share
        lead = self.sim_rate * expected_wall * float(self.params["replan_lead_factor"])
        now = max(stamps)
        lead = min(lead, MAX_REPLAN_LEAD, 0.5 * (self.threat_time - now))  # depart well before the threat
        return now + max(lead, MIN_REPLAN_LEAD)

    def _airborne(self) -> bool:
        """Every UAV's state was heard after t = 0: the mission is under way (a mid-run restart)."""
        return len(self.states) == len(self.ids) and all(state.stamp > 0 for state in self.states.values())

    def _job(self, request: Request) -> PlanJob | None:
        """The plan serving ``request`` (None: skipped, logged): the first plan, a takeover or a replan."""
        if self.current_plan is not None:
            return self._replan(request, self.current_plan)
        if self._airborne():
            return self._takeover(request)
        inputs = PlanInputs(self.planning_scenario, self.scenario.starts, [], list(self.ids))
        return self._plan_job(request.reason, inputs, 0.0, False, request.obstacles, whole=True)

    def _takeover(self, request: Request) -> PlanJob | None:
        start_time = self._replan_start(self.ids)
        if start_time is None:
            self.log("warn", "restarted mid-run but the UAV states are inconsistent; not planning")
            return None
        inputs = takeover_inputs([self.states[i] for i in self.ids], start_time, self.scenario,
                                 self.planning_scenario)
        self.log("info", f"UAVs already airborne: planning {inputs.replanned} from their current states")
        return self._plan_job("takeover", inputs, start_time, True, request.obstacles, whole=True)

    def _replan(self, request: Request, previous: SwarmPlan) -> PlanJob | None:
        replanned = list(self.ids) if request.uav_ids is None else list(request.uav_ids)
        start_time = request.departure if request.departure is not None else self._replan_start(replanned)
        if start_time is None:
            self.log("warn", f"replan ({request.reason}) skipped: no recent state of every UAV")
            return None
        inputs = replan_inputs(previous, replanned, start_time, self.scenario, self.planning_scenario,
                               MIN_REPLAN_LEAD)
        if inputs is None:
            self.log("info", f"replan ({request.reason}) skipped: every UAV concerned is (almost) at its goal")
            return None
        self.plan_id += 1
        return self._plan_job(request.reason, inputs, start_time, True, request.obstacles, whole=False)

    def _plan_job(self, reason: str, inputs: PlanInputs, start_time: float, replanning: bool,
                  obstacles: DynamicObstacles | None, whole: bool) -> PlanJob:
        params, algorithm = self.params, str(self.params["algorithm"])
        kwargs = dict(
            scenario=inputs.scenario, method=algorithm, seed=int(params["seed"]) + self.plan_id,
            n_waypoints=int(params["n_waypoints"]), n_particles=int(params["n_particles"]),
            max_iter=int(params["replan_iterations" if replanning else "max_iterations"]), starts=inputs.starts,
            start_time=start_time, others=inputs.others,
            attempts=int(params["replan_attempts" if replanning else "attempts"]),
            dynamic_obstacles=(obstacles or self.observed) if replanning else None,
            initial_paths=inputs.initial_paths, other_ids=inputs.other_ids,
            repair_budget=float(params["repair_budget"]),
            options=None if algorithm not in METHODS else parse_options(algorithm, params[f"{algorithm}_options"]))
        return PlanJob(self.plan_id, reason, tuple(inputs.replanned), start_time, whole,
                       int(params["progress_stride"]), kwargs)

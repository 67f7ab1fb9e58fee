"""Lockstep stepping of the world: when it may advance from control instant t_k to t_{k+1}.

In lockstep the world publishes the states of control instant t_k (stamp t_k) and advances to
t_{k+1} = t_k + control_period only when it holds

* a command stamped t_k from every agent whose UAV is still flying (not arrived or collided),
  except agents that are *silent*: an agent that has not answered ``agent_timeout`` wall seconds
  after the states of t_k went out is not waited for (its last command expires in simulated time
  as in free mode, the UAV flies on unaccelerated, HOLDING), until it answers a current instant
  again (after a partition an agent first works through the states it missed);
* the planner's answer (``PlannerSync``) to the obstacle observation published at t_k, if one was
  published there and the planner takes part (``wait_for_planner``); a planner silent for
  ``planner_timeout`` wall seconds is not waited for until it answers again;
* the plan of a pending replan, once t_{k+1} reaches the plan's effective time (the planning
  latency is simulated time: the world does not fly past the instant the new plan takes effect
  before it is out); given up after ``plan_timeout`` wall seconds (planner dead).

Stamps are integer nanoseconds compared exactly: agents echo the stamp of the state they answer.
This module is pure (no ROS): the world node feeds it messages and asks what blocks the step.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

NO_STAMP = -1


@dataclass
class PendingPlan:
    """A replan announced by the planner: its id and the instant it takes effect (ns)."""

    plan_id: int
    effective_ns: int


@dataclass
class LockstepGate:
    """The conditions of one lockstep step (see the module docstring); times: wall s, stamps: ns."""

    n_uavs: int
    agent_timeout: float
    planner_timeout: float
    plan_timeout: float
    wait_for_planner: bool = True
    current_ns: int = 0
    wait_began: float = 0.0
    observation_ns: int | None = None  # obstacle observation published at current_ns, awaiting an answer
    planner_ack_ns: int = NO_STAMP
    planner_silent: bool = False
    pending: PendingPlan | None = None
    latest_plan_id: int = -1
    command_ns: NDArray[np.int64] = field(init=False)
    silent: NDArray[np.bool_] = field(init=False)
    newly_silent: list[int] = field(default_factory=list)
    gave_up_on_plan: bool = False

    def __post_init__(self) -> None:
        self.command_ns = np.full(self.n_uavs, NO_STAMP, dtype=np.int64)
        self.silent = np.zeros(self.n_uavs, dtype=bool)

    def begin(self, stamp_ns: int, wall: float, observation: bool) -> None:
        """The states of control instant ``stamp_ns`` went out (with an obstacle observation or not)."""
        self.current_ns, self.wait_began = int(stamp_ns), wall
        self.observation_ns = int(stamp_ns) if observation else None

    def command(self, uav_index: int, stamp_ns: int) -> None:
        """A command from an agent: it answers for ``stamp_ns``; a silent agent rejoins once it
        answers the current instant (not while it works through a backlog of old states)."""
        self.command_ns[uav_index] = max(int(stamp_ns), int(self.command_ns[uav_index]))
        if stamp_ns >= self.current_ns:
            self.silent[uav_index] = False

    def planner_sync(self, stamp_ns: int, pending: PendingPlan | None) -> None:
        """The planner answered the observation ``stamp_ns``; ``pending`` is its announced replan."""
        self.planner_ack_ns = max(self.planner_ack_ns, int(stamp_ns))
        self.planner_silent = False
        self.pending = pending if pending is not None and pending.plan_id > self.latest_plan_id else None

    def plan(self, plan_id: int) -> None:
        """A plan arrived; it satisfies the pending replan of the same or a lower id."""
        self.latest_plan_id = max(self.latest_plan_id, int(plan_id))
        if self.pending is not None and self.latest_plan_id >= self.pending.plan_id:
            self.pending = None

    def all_commanded(self, stamp_ns: int) -> bool:
        """Every agent has answered ``stamp_ns`` (the start condition at t = 0)."""
        return bool(np.all(self.command_ns >= stamp_ns))

    def blockers(self, next_ns: int, active: NDArray[np.bool_], wall: float) -> list[str]:
        """What keeps the world from advancing to ``next_ns`` now (empty: it may advance).

        ``active``: UAVs still flying. Agents and a planner past their timeouts become silent
        (listed once in ``newly_silent`` / ``planner_silent``) and stop blocking."""
        self.newly_silent = []
        waited = wall - self.wait_began
        missing = active & ~self.silent & (self.command_ns < self.current_ns)
        if np.any(missing) and waited > self.agent_timeout:
            self.newly_silent = [int(i) for i in np.flatnonzero(missing)]
            self.silent[missing] = True
            missing[:] = False
        reasons = [f"command of UAV index {int(i)}" for i in np.flatnonzero(missing)]
        if (self.wait_for_planner and self.observation_ns is not None and not self.planner_silent
                and self.planner_ack_ns < self.observation_ns):
            if waited > self.planner_timeout:
                self.planner_silent = True
            else:
                reasons.append("planner's answer to the obstacle observation")
        if self.pending is not None and next_ns >= self.pending.effective_ns:
            if waited > self.plan_timeout:
                self.pending, self.gave_up_on_plan = None, True
            else:
                reasons.append(f"plan {self.pending.plan_id}")
        return reasons

    def notices(self, ids: Sequence[int], sim_time: float) -> list[str]:
        """The warnings of the last :meth:`blockers` at simulated time ``sim_time`` (``ids``: the UAV
        ids by index): agents newly not waited for, an announced replan given up (reported once)."""
        notes = []
        if self.newly_silent:
            notes.append(f"t={sim_time:.1f} s: agents of UAVs {[ids[i] for i in self.newly_silent]} silent for "
                         f"{self.agent_timeout:g} s: not waiting for them")
        if self.gave_up_on_plan:
            self.gave_up_on_plan = False
            notes.append(f"t={sim_time:.1f} s: the announced replan did not come within {self.plan_timeout:g} s: "
                         "flying on")
        return notes


def steps_per_period(control_period: float, step_size: float) -> int:
    """Integration steps per control period; ValueError unless the period is a whole multiple."""
    if not (np.isfinite(control_period) and control_period > 0):
        raise ValueError(f"control_period: must be a finite number > 0, got {control_period}")
    steps = round(control_period / step_size)
    if steps < 1 or abs(steps * step_size - control_period) > 1e-9 * max(control_period, 1.0):
        raise ValueError(f"control_period {control_period} s must be a whole multiple of step_size {step_size} s")
    return int(steps)


def pace_delay(next_sim: float, anchor_sim: float, anchor_wall: float, wall: float, real_time_factor: float) -> float:
    """Wall seconds to wait before simulated time ``next_sim`` is allowed under a real-time cap
    (``real_time_factor`` <= 0: no cap, 0)."""
    if real_time_factor <= 0:
        return 0.0
    return max(anchor_wall + (next_sim - anchor_sim) / real_time_factor - wall, 0.0)

"""The world's start-up sequence: when the simulated clock may leave t = 0, and the heartbeats until then.

The clock stays at 0 until

1. the plan is out (the agents can answer only then),
2. the nodes of ``start_after_subscribers`` (run monitor, recorder) take the states: each subscribes
   to /swarm/states or to every /uavN/state, and the world's publishers there are *matched* with
   every QoS-compatible subscription the graph shows (discovery completed, not only announced:
   a reader that joined after the last heartbeat would otherwise miss t = 0 with volatile
   durability). The first time this holds, the states of t = 0 go out once more, for them;
3. every UAV's agent has commanded (``wait_for_agents``; the lockstep gate's stamps or the free
   mode's commanded UAVs, fed in as one boolean),

or at once when ``wait_for_agents`` is off or the world resumed mid-run (t > 0). A first plan with
infeasible UAVs (the planner's diagnosis in its PathCosts) is refused unless ``allow_infeasible``:
the clock never starts (whatever ``wait_for_agents``), and a feasible plan arriving later lifts the
refusal. Once the clock runs, plans are not judged here (the planner keeps the previous path of a
UAV whose replan is infeasible). Until then the
states of t = 0 are republished as a heartbeat every ``heartbeat_period`` wall seconds, every
``planning_heartbeat_period`` while no plan is out (nobody commands yet: the CPU goes to the
planner), and at once when the first plan arrives.

Pure (no ROS): the node feeds graph facts and wall times as plain values and acts on the answers.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass


@dataclass(frozen=True)
class Endpoints:
    """One state topic as the graph shows it: the subscribing nodes, how many of the subscriptions
    can take the world's QoS, and how many the world's publisher is matched with."""

    nodes: frozenset[str]
    compatible: int
    matched: int

    @property
    def complete(self) -> bool:
        """Discovery has completed: the publisher is matched with every compatible subscription."""
        return self.matched >= self.compatible


def subscribers_reached(awaited: set[str], swarm: Endpoints, per_uav: Iterable[Endpoints]) -> bool:
    """Whether states published now reach every node of ``awaited``: on /swarm/states (``swarm``), or
    else on each /uavN/state (``per_uav``, consumed lazily: it stops at the first topic that fails)."""
    on_uav_topics = awaited - swarm.nodes
    if awaited - on_uav_topics and not swarm.complete:
        return False
    if not on_uav_topics:
        return True
    return all(not on_uav_topics - topic.nodes and topic.complete for topic in per_uav)


@dataclass(frozen=True)
class Poll:
    """The answer of :meth:`StartUp.poll`: what the world does now, in this order."""

    republish: bool  # the awaited nodes were just reached: publish the states of t = 0 once more
    begin: bool  # start the clock now (the first time ``started`` holds)
    started: bool  # the clock runs (or may run)


class StartUp:
    """The start-up state machine of the world (see the module docstring); wall times in seconds."""

    def __init__(self, *, wait_for_agents: bool, awaited: Iterable[str], heartbeat_period: float,
                 planning_heartbeat_period: float, allow_infeasible: bool = False) -> None:
        self.wait_for_agents = wait_for_agents
        self.allow_infeasible = allow_infeasible
        self.refused = False  # the plan out is infeasible and not allowed: the clock stays at 0
        self.awaited = {name for name in awaited if name}
        self.heartbeat_period = heartbeat_period
        self.planning_heartbeat_period = planning_heartbeat_period
        self.plan_out = False
        self.running = False
        self.next_heartbeat = 0.0

    def on_plan(self, feasible: bool = True) -> bool:
        """A plan arrived (``feasible``: for every UAV); returns whether it is refused. The first accepted
        one makes a heartbeat due at once (the agents can answer now)."""
        if not self.running:
            self.refused = not feasible and not self.allow_infeasible
            if self.refused:
                return True
        if not self.plan_out:
            self.next_heartbeat = 0.0
        self.plan_out = True
        return False

    def _holding(self, sim_time: float) -> bool:
        return self.wait_for_agents and sim_time <= 0

    def awaited_now(self, sim_time: float) -> set[str]:
        """The nodes whose reach :meth:`poll` needs now (empty: none; the node asks the graph only then)."""
        return set(self.awaited) if self._holding(sim_time) and self.plan_out else set()

    def poll(self, sim_time: float, all_commanded: bool, reached: bool) -> Poll:
        """Whether the world runs at simulated time ``sim_time``: ``all_commanded``, every agent has
        answered t = 0; ``reached``, :func:`subscribers_reached` of :meth:`awaited_now` (ignored when
        that is empty)."""
        republish = False
        if self.refused:
            started = False
        elif not self._holding(sim_time):
            started = True
        elif not self.plan_out or (self.awaited and not reached):
            started = False
        else:
            republish = bool(self.awaited)
            self.awaited = set()
            started = all_commanded
        begin = started and not self.running
        self.running = self.running or begin
        return Poll(republish=republish, begin=begin, started=started)

    def heartbeat_due(self, wall: float) -> bool:
        """Whether a start-up heartbeat is due at ``wall``; if so, the next one is scheduled."""
        if wall < self.next_heartbeat:
            return False
        self.next_heartbeat = wall + (self.heartbeat_period if self.plan_out else self.planning_heartbeat_period)
        return True

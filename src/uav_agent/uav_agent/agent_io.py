"""The inputs and outputs of an agent process: state samples, and the batched topics of grouped agents.

StateSample is one UAV state as the agent uses it (from a swarm_msgs/UavState, a packed
swarm_msgs/SwarmState row or a nav_msgs/Odometry). StateRouter subscribes once per process to the
states its agents listen to, PlanStore to the swarm plan; CommandBatch sends a process's commands
and formation statuses of one state stamp as one message each (see agent_node's module docstring
for when they are used).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3
from nav_msgs.msg import Odometry
from rclpy.node import Node

import swarm_topics as topics
from swarm_msgs.msg import FormationStatus, FormationStatusArray, SwarmCommand, SwarmPlan, SwarmState, UavState
from swarm_topics.swarm_states import unpack_swarm_state
from uav_agent.agent_core import timed_plan
from uav_agent.frames import body_to_world
from uav_agent.leader_follower import TimedPath

PLANS_KEPT = 4  # swarm plans kept by id (the one in force and the ones announced after it)


def seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def nanoseconds(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def xyz(vector) -> np.ndarray:
    return np.array([vector.x, vector.y, vector.z])


@dataclass(frozen=True)
class StateSample:
    """One UAV state as the agent uses it, from a swarm_msgs/UavState or a nav_msgs/Odometry."""

    uav_id: int
    stamp: Time
    position: np.ndarray  # m, world ENU
    velocity: np.ndarray  # m/s, world ENU
    mode: int  # UavState.MODE_*
    plan_id: int  # the plan in force at this stamp (-1: none yet)

    @classmethod
    def from_state(cls, msg: UavState) -> StateSample:
        """A swarm_msgs/UavState as it is."""
        return cls(int(msg.uav_id), msg.header.stamp, xyz(msg.position), xyz(msg.velocity), int(msg.mode),
                   int(msg.plan_id))

    @classmethod
    def from_odometry(cls, uav_id: int, msg: Odometry, plan_id: int) -> StateSample:
        """A nav_msgs/Odometry: body-frame twist rotated into the world; ValueError if its attitude is unusable."""
        q = msg.pose.pose.orientation
        velocity = body_to_world((q.w, q.x, q.y, q.z), xyz(msg.twist.twist.linear))
        return cls(uav_id, msg.header.stamp, xyz(msg.pose.pose.position), velocity, UavState.MODE_FLYING, plan_id)


class StateRouter:
    """The state subscriptions of all the agents of one process (``--group``), made once.

    ``state_input: swarm``: one subscription per /uavN/state topic that an agent of the process
    listens to; ``swarm_states``: one subscription to /swarm/states for the whole process. In a
    chain with the leader reference, each state is wanted by its own agent, two neighbours and
    (the leader's) every follower: either way each state is converted once and handed to every
    agent of the process that listens to that UAV.
    """

    def __init__(self) -> None:
        self.handlers: dict[int, list[Callable[[StateSample], None]]] = {}
        self.batched_node: Node | None = None  # the node holding the /swarm/states subscription
        self.malformed = 0

    def listen(self, node: Node, uav_id: int, handler: Callable[[StateSample], None], batched: bool) -> None:
        """``handler`` gets every state of ``uav_id`` (the first listener's node holds the subscription)."""
        if batched and self.batched_node is None:
            self.batched_node = node
            node.create_subscription(SwarmState, topics.SWARM_STATES, self._dispatch_all, topics.CONTROL_QOS)
        if uav_id not in self.handlers:
            self.handlers[uav_id] = []
            if not batched:
                node.create_subscription(UavState, topics.uav_state(uav_id),
                                         lambda msg, uav_id=uav_id: self._dispatch(uav_id, msg), topics.CONTROL_QOS)
        self.handlers[uav_id].append(handler)

    def _dispatch(self, uav_id: int, msg: UavState) -> None:
        sample = StateSample.from_state(msg)
        for handler in self.handlers[uav_id]:
            handler(sample)

    def _dispatch_all(self, msg: SwarmState) -> None:
        try:
            states = unpack_swarm_state(msg)
        except ValueError as error:
            self.malformed += 1
            self.batched_node.get_logger().warn(f"dropped a swarm state ({error}; {self.malformed} so far)",
                                                throttle_duration_sec=5.0)
            return
        for row, uav_id in enumerate(states.uav_ids.tolist()):
            handlers = self.handlers.get(uav_id)
            if handlers:
                sample = StateSample(uav_id, msg.header.stamp, states.positions[row].copy(),
                                     states.velocities[row].copy(), int(states.modes[row]), states.plan_id)
                for handler in handlers:
                    handler(sample)


class PlanStore:
    """The swarm plans of all the agents of one process: /swarm/plan subscribed and converted once.

    Keeps the last PLANS_KEPT plans by id as {uav id: (pose times (P,), waypoints (P, 3))}, and
    builds each plan's TimedPaths once per blend time for all the agents (agent_core.timed_plan):
    they share the paths, and so each path's reference at one instant is computed once.
    """

    def __init__(self) -> None:
        self.plans: dict[int, dict[int, tuple[np.ndarray, np.ndarray]]] = {}
        self._timed: dict[tuple[int, float], dict[int, TimedPath | tuple]] = {}
        self._listeners: list[Callable[[], None]] = []

    def listen(self, node: Node, on_plan: Callable[[], None]) -> None:
        """``on_plan()`` after every new plan (the first listener's node holds the subscription)."""
        if not self._listeners:
            node.create_subscription(SwarmPlan, topics.PLAN, self._on_plan, topics.PLAN_QOS)
        self._listeners.append(on_plan)

    def _on_plan(self, msg: SwarmPlan) -> None:
        plan_id, paths = int(msg.plan_id), {}
        for uav_id, path in zip(msg.uav_ids, msg.paths, strict=False):
            paths[int(uav_id)] = (np.array([seconds(p.header.stamp) for p in path.poses]),
                                  np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                                            for p in path.poses]).reshape(-1, 3))
        self.plans[plan_id] = paths
        for old in sorted(self.plans)[:-PLANS_KEPT]:
            del self.plans[old]
        self._timed = {key: timed for key, timed in self._timed.items() if key[0] in self.plans and key[0] != plan_id}
        for on_plan in self._listeners:
            on_plan()

    def timed(self, plan_id: int, blend_time: float) -> dict[int, TimedPath | tuple]:
        """Plan ``plan_id``'s paths as TimedPaths (a malformed one as it came: the agent rejects it)."""
        key = (plan_id, blend_time)
        if key not in self._timed:
            self._timed[key] = timed_plan(self.plans[plan_id], blend_time)
        return self._timed[key]


class CommandBatch:
    """The commands and formation statuses of all the agents of one process with
    ``command_output: swarm_commands``.

    Each agent reports every own-state stamp it has answered, with its command (None when it has
    none: arrived, no plan yet) and its formation status if one is due. The batch of a stamp is
    published as one SwarmCommand (and one FormationStatusArray) once every member has answered
    that stamp or a later one; a member's newer stamp first sends an older incomplete batch, and
    :meth:`flush_stale` sends one older than ``timeout`` wall s.
    """

    def __init__(self) -> None:
        self.members: dict[int, int] = {}  # uav_id -> newest stamp answered, ns
        self.command_pub = self.status_pub = None
        self.stamp: Time | None = None
        self.stamp_ns = -1
        self.since = 0.0
        self.commands: dict[int, tuple[float, float, float]] = {}
        self.statuses: list[FormationStatus] = []

    def join(self, node: Node, uav_id: int) -> None:
        """``uav_id``'s agent answers through this batch (the first member's node publishes)."""
        if self.command_pub is None:
            self.command_pub = node.create_publisher(SwarmCommand, topics.SWARM_COMMANDS, topics.CONTROL_QOS)
            self.status_pub = node.create_publisher(FormationStatusArray, topics.SWARM_FORMATION_STATUS,
                                                    topics.STATUS_QOS)
        self.members[uav_id] = -1

    def answer(self, uav_id: int, stamp: Time, acceleration: tuple[float, float, float] | None,
               status: FormationStatus | None = None) -> None:
        """``uav_id`` answered the state of ``stamp`` (a repeated stamp: the world asks again)."""
        stamp_ns = nanoseconds(stamp)
        if stamp_ns != self.stamp_ns:
            self.flush()
            self.stamp, self.stamp_ns, self.since = stamp, stamp_ns, time.monotonic()
        self.members[uav_id] = max(self.members[uav_id], stamp_ns)
        if acceleration is not None:
            self.commands[uav_id] = acceleration
        if status is not None:
            self.statuses.append(status)
        if min(self.members.values()) >= stamp_ns:
            self.flush()

    def flush(self) -> None:
        """Publish the pending commands and statuses (if any), one message each."""
        if self.commands:
            msg = SwarmCommand(uav_ids=list(self.commands))
            msg.header.stamp = self.stamp
            msg.header.frame_id = "world"
            msg.accelerations = [Vector3(x=x, y=y, z=z) for x, y, z in self.commands.values()]
            self.command_pub.publish(msg)
        if self.statuses:
            self.send_statuses(self.statuses)
        self.commands, self.statuses = {}, []

    def send_statuses(self, statuses: list[FormationStatus]) -> None:
        """Publish formation statuses now (a holding agent's, outside any answer)."""
        msg = FormationStatusArray(statuses=statuses)
        msg.header.stamp = statuses[0].header.stamp
        self.status_pub.publish(msg)

    def flush_stale(self, timeout: float) -> None:
        """Send a batch that waited ``timeout`` wall s for its missing members as it is."""
        if (self.commands or self.statuses) and time.monotonic() - self.since > timeout:
            self.flush()

"""The inputs and outputs of an agent process: state samples, the batched topics of grouped agents, messages.

StateSample is one UAV state as the agent uses it (from a swarm_msgs/UavState, a packed
swarm_msgs/SwarmState row or a nav_msgs/Odometry). StateRouter subscribes once per process to the
states its agents listen to, PlanStore to the swarm plan; CommandBatch sends a process's commands
and formation statuses of one state stamp as one message each, when uav_agent.batch_completion
says so (see agent_node's module docstring for when they are used). AgentOutputs publishes one
agent's answers; ``formation_status``, ``accel_command`` and ``velocity_setpoint`` build them.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelStamped, TwistStamped, Vector3
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.publisher import Publisher

import swarm_topics as topics
from swarm_msgs.msg import (
    FormationStatus,
    FormationStatusArray,
    ObstacleSet,
    SwarmCommand,
    SwarmPlan,
    SwarmState,
    UavState,
)
from swarm_topics.swarm_states import unpack_swarm_state
from uav_agent.agent_core import AgentCommand, timed_plan
from uav_agent.batch_completion import Acceleration, Batch, BatchCompletion
from uav_agent.frames import body_to_world
from world_sim.messages import nanoseconds_of, seconds_of
from world_sim.timed_path import TimedPath

SwarmHandler = Callable[[Time, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]  # stamp, ids, x, v, modes
ObstacleHandler = Callable[[Time, np.ndarray, np.ndarray, np.ndarray], None]  # stamp, centres, velocities, radii
PLANS_KEPT = 4  # swarm plans kept by id (the one in force and the ones announced after it)


def xyz(vector: Vector3) -> np.ndarray:
    """A geometry_msgs Vector3/Point as a (3,) array."""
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
    def from_odometry(cls, uav_id: int, msg: Odometry, plan_id: int, world_frame: str = "") -> StateSample:
        """A nav_msgs/Odometry: body-frame twist rotated into the world; ValueError if its header frame is not
        ``world_frame`` ('' accepts any) or its attitude is unusable."""
        if world_frame and msg.header.frame_id != world_frame:
            raise ValueError(f"frame {msg.header.frame_id!r} is not {world_frame!r}")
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
        self.swarm_handlers: list[SwarmHandler] = []
        self.obstacle_handlers: list[ObstacleHandler] = []
        self.batched_node: Node | None = None  # the node holding the /swarm/states subscription
        self.malformed = 0

    def _subscribe_swarm(self, node: Node) -> None:
        if self.batched_node is None:
            self.batched_node = node
            node.create_subscription(SwarmState, topics.SWARM_STATES, self._dispatch_all, topics.CONTROL_QOS)

    def listen(self, node: Node, uav_id: int, handler: Callable[[StateSample], None], batched: bool) -> None:
        """``handler`` gets every state of ``uav_id`` (the first listener's node holds the subscription)."""
        if batched:
            self._subscribe_swarm(node)
        if uav_id not in self.handlers:
            self.handlers[uav_id] = []
            if not batched:
                node.create_subscription(UavState, topics.uav_state(uav_id), partial(self._dispatch, uav_id),
                                         topics.CONTROL_QOS)
        self.handlers[uav_id].append(handler)

    def listen_swarm(self, node: Node, on_states: SwarmHandler, on_obstacles: ObstacleHandler) -> None:
        """The safety filter's inputs: ``on_states(stamp, ids, positions, velocities, modes)`` with every
        /swarm/states message (before its rows go to the per-UAV handlers), ``on_obstacles(stamp,
        centres, velocities, radii)`` with the moving obstacles of every /world/obstacles message."""
        self._subscribe_swarm(node)
        if not self.obstacle_handlers:
            node.create_subscription(ObstacleSet, topics.OBSTACLES, self._dispatch_obstacles, topics.CONTROL_QOS)
        self.swarm_handlers.append(on_states)
        self.obstacle_handlers.append(on_obstacles)

    def _dispatch_obstacles(self, msg: ObstacleSet) -> None:
        moving = msg.dynamic_obstacles
        centres = np.array([[o.position.x, o.position.y] for o in moving]).reshape(-1, 2)
        velocities = np.array([[o.velocity.x, o.velocity.y] for o in moving]).reshape(-1, 2)
        radii = np.array([o.radius for o in moving], dtype=float)
        if not (np.isfinite(centres).all() and np.isfinite(velocities).all() and np.isfinite(radii).all()):
            self.malformed += 1
            if self.batched_node is not None:
                self.batched_node.get_logger().warn(f"dropped an obstacle set (non-finite fields; {self.malformed} "
                                                    "malformed so far)", throttle_duration_sec=5.0)
            return
        for handler in self.obstacle_handlers:
            handler(msg.header.stamp, centres, velocities, radii)

    def _dispatch(self, uav_id: int, msg: UavState) -> None:
        sample = StateSample.from_state(msg)
        for handler in self.handlers[uav_id]:
            handler(sample)

    def _dispatch_all(self, msg: SwarmState) -> None:
        try:
            states = unpack_swarm_state(msg)
        except ValueError as error:
            self.malformed += 1
            if self.batched_node is not None:
                self.batched_node.get_logger().warn(f"dropped a swarm state ({error}; {self.malformed} so far)",
                                                    throttle_duration_sec=5.0)
            return
        for on_states in self.swarm_handlers:
            on_states(msg.header.stamp, states.uav_ids, states.positions, states.velocities, states.modes)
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
            paths[int(uav_id)] = (np.array([seconds_of(p.header.stamp) for p in path.poses]),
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
    ``command_output: swarm_commands``: published as one SwarmCommand (and one
    FormationStatusArray) per state stamp when uav_agent.batch_completion.BatchCompletion says so."""

    def __init__(self) -> None:
        self.completion: BatchCompletion[Time, FormationStatus] = BatchCompletion()
        self.command_pub: Publisher | None = None  # created by the first member's node
        self.status_pub: Publisher | None = None

    def join(self, node: Node, uav_id: int) -> None:
        """``uav_id``'s agent answers through this batch (the first member's node publishes)."""
        if self.command_pub is None:
            self.command_pub = node.create_publisher(SwarmCommand, topics.SWARM_COMMANDS, topics.CONTROL_QOS)
            self.status_pub = node.create_publisher(FormationStatusArray, topics.SWARM_FORMATION_STATUS,
                                                    topics.STATUS_QOS)
        self.completion.join(uav_id)

    def answer(self, uav_id: int, stamp: Time, acceleration: Acceleration | None,
               status: FormationStatus | None = None, *, wall: float) -> None:
        """``uav_id`` answered the state of ``stamp`` at wall time ``wall`` (a repeated stamp: the world asks again)."""
        for batch in self.completion.answer(uav_id, nanoseconds_of(stamp), stamp, acceleration, status, wall):
            self._send(batch)

    def flush_stale(self, timeout: float, *, wall: float) -> None:
        """Send a batch that waited ``timeout`` wall s for its missing members as it is."""
        batch = self.completion.stale(timeout, wall)
        if batch is not None:
            self._send(batch)

    def _send(self, batch: Batch[Time, FormationStatus]) -> None:
        if batch.commands and self.command_pub is not None:
            msg = SwarmCommand(uav_ids=list(batch.commands))
            msg.header.stamp = batch.stamp
            msg.header.frame_id = "world"
            msg.accelerations = [Vector3(x=x, y=y, z=z) for x, y, z in batch.commands.values()]
            self.command_pub.publish(msg)
        if batch.statuses:
            self.send_statuses(batch.statuses)

    def send_statuses(self, statuses: list[FormationStatus]) -> None:
        """Publish formation statuses now (a holding agent's, outside any answer)."""
        msg = FormationStatusArray(statuses=statuses)
        msg.header.stamp = statuses[0].header.stamp
        if self.status_pub is not None:
            self.status_pub.publish(msg)


class AgentOutputs:
    """One agent's publications: its command (on /uavN/cmd_accel or through the process's CommandBatch), the
    velocity setpoint (/uavN/cmd_vel, with ``velocity_setpoint``) and its formation status."""

    def __init__(self, node: Node, uav_id: int, batch: CommandBatch | None, velocity_setpoint: bool,
                 frame: str) -> None:
        self.uav_id, self.batch, self.frame = uav_id, batch, frame
        if batch is not None:
            batch.join(node, uav_id)
        self.command_pub = None if batch is not None else node.create_publisher(
            AccelStamped, topics.uav_command(uav_id), topics.CONTROL_QOS)
        self.status_pub = node.create_publisher(FormationStatus, topics.uav_formation_status(uav_id), topics.STATUS_QOS)
        self.velocity_pub = node.create_publisher(TwistStamped, topics.uav_velocity_command(uav_id),
                                                  topics.CONTROL_QOS) if velocity_setpoint else None

    def command(self, stamp: Time, acceleration: Acceleration, velocity: np.ndarray, horizon: float, wall: float,
                status: FormationStatus | None = None) -> None:
        """The command answering the state of ``stamp`` and the velocity setpoint v + a * ``horizon`` from that
        state's velocity; a batch takes the status due with it."""
        if self.batch is not None:
            self.batch.answer(self.uav_id, stamp, acceleration, status, wall=wall)
        elif self.command_pub is not None:
            self.command_pub.publish(accel_command(stamp, acceleration, self.frame))
        if self.velocity_pub is not None:
            self.velocity_pub.publish(velocity_setpoint(stamp, velocity, acceleration, horizon, self.frame))

    def no_command(self, stamp: Time, status: FormationStatus | None, wall: float) -> None:
        """The state of ``stamp`` answered without a command (arrived, no plan yet): a batch counts the answer."""
        if self.batch is not None:
            self.batch.answer(self.uav_id, stamp, None, status, wall=wall)

    def status(self, status: FormationStatus, holding: bool = False) -> None:
        """On /uavN/formation_status (batched: only while someone subscribes, the batch sends it with the answer;
        a holding agent's status goes out in the batch's status message at once)."""
        if holding and self.batch is not None:
            self.batch.send_statuses([status])
        if self.batch is None or self.status_pub.get_subscription_count():
            self.status_pub.publish(status)

    def flush_stale(self, timeout: float, wall: float) -> None:
        """A batch that waited ``timeout`` wall s for its missing members goes out as it is."""
        if self.batch is not None:
            self.batch.flush_stale(timeout, wall=wall)


def formation_status(uav_id: int, stamp: Time, command: AgentCommand | None, mode: int, dropped: Counter[str],
                     tau: float, safety: SafetyTally | None = None) -> FormationStatus:
    """The swarm_msgs/FormationStatus of an answer (``command`` None: no command, the figures are nan;
    ``safety``: the filter's counts, None when it is off)."""
    status = FormationStatus(
        uav_id=uav_id, consensus_delay=float(tau), mode=mode,
        formation_error=float(command.formation_error) if command else float("nan"),
        velocity_disagreement=float(command.velocity_disagreement) if command else float("nan"),
        neighbours_heard=list(command.neighbours_heard) if command else [],
        leader_heard=bool(command.leader_heard) if command else False,
        dropped_invalid=dropped["invalid"], dropped_unknown_id=dropped["unknown_id"],
        dropped_stale=dropped["stale"], dropped_injected_loss=dropped["injected_loss"],
        plans_rejected=dropped["plans_rejected"])
    if command:
        status.plan_deviation.x, status.plan_deviation.y, status.plan_deviation.z = map(float, command.plan_deviation)
    else:
        status.plan_deviation.x = status.plan_deviation.y = status.plan_deviation.z = float("nan")
    result = command.safety if command else None
    if safety is not None:
        status.safety_active = True
        status.safety_commands, status.safety_changes, status.safety_fallbacks = \
            safety.commands, safety.changes, safety.fallbacks
        status.safety_max_deviation, status.safety_last_fallback = float(safety.max_deviation), \
            float(safety.last_fallback)
    status.safety_deviation = status.safety_barrier = float("nan")
    if result is not None:
        status.safety_changed, status.safety_fallback, status.safety_binding = \
            bool(result.changed), bool(result.fallback), result.binding
        status.safety_deviation, status.safety_barrier = float(result.deviation), float(result.barrier)
    status.header.stamp = stamp
    return status


@dataclass(frozen=True)
class SafetyTally:
    """The safety filter's counts for a formation status."""

    commands: int
    changes: int
    fallbacks: int
    max_deviation: float  # m/s²
    last_fallback: float  # s (nan: none)


def accel_command(stamp: Time, acceleration: Acceleration, frame: str) -> AccelStamped:
    """The commanded acceleration answering the state of ``stamp`` (/uavN/cmd_accel)."""
    out = AccelStamped()
    out.header.stamp = stamp
    out.header.frame_id = frame
    out.accel.linear.x, out.accel.linear.y, out.accel.linear.z = acceleration
    return out


def velocity_setpoint(stamp: Time, velocity: np.ndarray, acceleration: Acceleration, horizon: float,
                      frame: str) -> TwistStamped:
    """The velocity setpoint v + a * horizon in the world frame (/uavN/cmd_vel)."""
    setpoint = TwistStamped()
    setpoint.header.stamp = stamp
    setpoint.header.frame_id = frame
    setpoint.twist.linear.x, setpoint.twist.linear.y, setpoint.twist.linear.z = \
        map(float, velocity + np.asarray(acceleration) * horizon)
    return setpoint

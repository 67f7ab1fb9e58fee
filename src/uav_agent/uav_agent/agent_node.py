"""agent node: one UAV's formation controller under /uavN (thin wrapper over FormationAgent).

Subscribes to the swarm plan (its own path and the neighbours' references), its own state and
its graph neighbours' states; publishes the commanded acceleration (/uavN/cmd_accel, stamped with
the state it answers) once per own-state stamp, and its formation status. With no own state for
``state_timeout`` wall seconds (world gone) it holds: it reports MODE_HOLDING until states return.

The command for stamp t uses only messages stamped at or before t, whatever order they arrived
in: it is computed once the own state of t, the state of t of every graph neighbour
(``wait_for_neighbours``) and the plan in force at t (the state's ``plan_id``) are all there, or
after ``sync_timeout`` wall seconds with what has arrived (counted, warned). A plan takes effect
at the first own state that names it (the world decides the instant); a repeated state (the
world's start-up heartbeat) gets the same command again.

``agent_node --group 0,1,2 --ros-args ...`` runs several agents in one process and executor
(one DDS participant), for large swarms; each keeps its own node name /uavN/agent.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import AccelStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

import swarm_topics as topics
from swarm_msgs.msg import FormationStatus, SwarmPlan, UavState
from uav_agent.agent_core import FormationAgent, LinkSettings
from uav_agent.consensus_cli import ConfigError, load_config

PLANS_KEPT = 4  # swarm plans kept by id (the one in force and the ones announced after it)

LINK_PARAMETERS = {
    "communication_delay": ("tau", "Delay tau used by the consensus protocol, s (>= 0; < 0: formation config)"),
    "extra_delay": ("extra_delay", "Injected extra delay on neighbour links, s (>= 0)"),
    "delay_jitter": ("delay_jitter", "Injected uniform jitter on neighbour links, s (>= 0)"),
    "loss_probability": ("loss_probability", "Injected neighbour-message loss probability in [0, 1]"),
    "max_message_age": ("max_message_age", "Drop messages older than this, s (>= 0)"),
    "future_tolerance": ("future_tolerance", "Drop messages stamped further ahead than this, s (>= 0)"),
    "neighbour_timeout": ("neighbour_timeout", "Neighbour not heard for this long leaves the sum, s (>= 0)"),
    "max_extrapolation": ("max_extrapolation", "Dead-reckon a neighbour's last sample at most this long, s (>= 0)"),
    "blend_time": ("blend_time", "Corner blending time of the reference path, s (>= 0)"),
}


def _seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _nanoseconds(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _xyz(vector) -> np.ndarray:
    return np.array([vector.x, vector.y, vector.z])


class AgentNode(Node):
    """ROS wrapper of one FormationAgent."""

    def __init__(self, uav_id: int | None = None) -> None:
        namespace = topics.uav_namespace(uav_id) if uav_id is not None else None
        overrides = [Parameter("uav_id", value=uav_id)] if uav_id is not None else []
        super().__init__("agent", **({"namespace": namespace} if namespace else {}),
                         parameter_overrides=overrides)
        self.declare_parameter("uav_id", 0, ParameterDescriptor(description="UAV id (>= 0)", read_only=True))
        self.declare_parameter("formation_config", "", ParameterDescriptor(
            description="Formation/consensus YAML (config/formation.yaml)", read_only=True))
        self.declare_parameter("seed", 0, ParameterDescriptor(description="Seed of the loss/jitter injection",
                                                              read_only=True))
        self.declare_parameter("state_timeout", 2.0, ParameterDescriptor(
            description="Hold when no own state came for this many wall seconds (> 0)"))
        self.declare_parameter("status_period", 0.5, ParameterDescriptor(
            description="Simulated seconds between formation status messages (> 0)"))
        self.declare_parameter("wait_for_neighbours", True, ParameterDescriptor(
            description="Command for a stamp only once every graph neighbour's state of that stamp arrived "
                        "(reproducible lockstep runs); false: as soon as the own state is there"))
        self.declare_parameter("sync_timeout", 1.0, ParameterDescriptor(
            description="Wall seconds to wait for the neighbours' states and the plan in force (> 0)"))
        defaults = LinkSettings()
        for name, (field, description) in LINK_PARAMETERS.items():
            default = -1.0 if name == "communication_delay" else float(getattr(defaults, field))
            self.declare_parameter(name, default, ParameterDescriptor(description=description))
        self.uav_id = int(self.get_parameter("uav_id").value)
        self.config = load_config(self.get_parameter("formation_config").value)
        self.agent = FormationAgent(self.uav_id, self.config, self._link_settings({}),
                                    seed=int(self.get_parameter("seed").value))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.holding = True
        self.last_state_wall = -math.inf
        self.next_status = 0.0
        self.arrived = False
        self.plans: dict[int, dict[int, tuple[np.ndarray, np.ndarray]]] = {}
        self.applied_plan: int | None = None
        self.waiting: UavState | None = None  # own state whose command waits for its inputs
        self.waiting_since = 0.0
        self.own_stamp = -math.inf  # s, newest own state seen
        self.neighbour_stamps: dict[int, int] = {}  # ns, newest state seen per neighbour
        self.last_command: tuple[int, AccelStamped] | None = None  # (stamp ns, command sent)
        self.sync_timeouts = 0

        self.command_pub = self.create_publisher(AccelStamped, topics.uav_command(self.uav_id), topics.CONTROL_QOS)
        self.status_pub = self.create_publisher(FormationStatus, topics.uav_formation_status(self.uav_id),
                                                topics.CONTROL_QOS)
        self.create_subscription(UavState, topics.uav_state(self.uav_id), self._on_own_state, topics.CONTROL_QOS)
        for neighbour in self.agent.neighbour_ids:
            self.create_subscription(UavState, topics.uav_state(neighbour), self._on_neighbour_state,
                                     topics.CONTROL_QOS)
        self.create_subscription(SwarmPlan, topics.PLAN, self._on_plan, topics.PLAN_QOS)
        self.create_timer(0.1, self._watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _link_settings(self, changes: dict) -> LinkSettings:
        values = {}
        for name, (field, _) in LINK_PARAMETERS.items():
            value = float(changes.get(name, self.get_parameter(name).value))
            if name == "communication_delay" and value < 0:
                value = self.config.tau
            values[field] = value
        return LinkSettings(**values)

    def _on_set_parameters(self, params: list) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in LINK_PARAMETERS}
        for name in ("state_timeout", "status_period", "sync_timeout"):
            for p in params:
                if p.name == name and not (isinstance(p.value, (int, float)) and p.value > 0):
                    return SetParametersResult(successful=False, reason=f"{name} must be a number > 0")
        if not changes:
            return SetParametersResult(successful=True)
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in changes.values()):
            return SetParametersResult(successful=False, reason="link parameters must be numbers")
        delay = changes.get("communication_delay")
        if delay is not None and delay < 0 and delay != -1:
            return SetParametersResult(successful=False,
                                       reason="communication_delay must be >= 0 (or -1 for the formation config's)")
        try:
            self.agent.link = self._link_settings(changes)
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _on_plan(self, msg: SwarmPlan) -> None:
        paths = {}
        for uav_id, path in zip(msg.uav_ids, msg.paths, strict=False):
            paths[int(uav_id)] = (np.array([_seconds(p.header.stamp) for p in path.poses]),
                                  np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                                            for p in path.poses]).reshape(-1, 3))
        self.plans[int(msg.plan_id)] = paths
        for old in sorted(self.plans)[:-PLANS_KEPT]:
            del self.plans[old]
        self._try_command()

    def _apply_plan(self, plan_id: int, now: float) -> None:
        """Make ``plan_id`` the plan flown from ``now`` (own path re-anchored at the current position)."""
        paths = self.plans[plan_id]
        self.applied_plan = plan_id
        if self.uav_id not in paths or not self.agent.set_plan(plan_id, paths) \
                or not self.agent.set_own_path(*paths[self.uav_id], now):
            self.get_logger().warn(f"rejected swarm plan {plan_id} (malformed or without UAV {self.uav_id})",
                                   throttle_duration_sec=5.0)

    def _on_neighbour_state(self, msg: UavState) -> None:
        if msg.uav_id in self.agent.weights:
            self.neighbour_stamps[msg.uav_id] = max(self.neighbour_stamps.get(msg.uav_id, -1),
                                                    _nanoseconds(msg.header.stamp))
        stamp = _seconds(msg.header.stamp)
        now = self.own_stamp if math.isfinite(self.own_stamp) else stamp
        reason = self.agent.on_neighbour_state(msg.uav_id, stamp, _xyz(msg.position), _xyz(msg.velocity), now,
                                               msg.mode)
        if reason is not None and reason != "injected_loss":
            self.get_logger().warn(f"dropped neighbour state ({reason})", throttle_duration_sec=5.0)
        self._try_command()

    def _on_own_state(self, msg: UavState) -> None:
        if msg.uav_id != self.uav_id:
            self.agent.dropped["unknown_id"] += 1
            self.get_logger().warn("dropped own state with a foreign uav_id", throttle_duration_sec=5.0)
            return
        stamp_ns = _nanoseconds(msg.header.stamp)
        self.last_state_wall = time.monotonic()
        if self.last_command is not None and stamp_ns <= self.last_command[0]:
            if stamp_ns == self.last_command[0]:
                self.command_pub.publish(self.last_command[1])  # the world asks again (start-up heartbeat)
            return
        self.own_stamp = max(self.own_stamp, _seconds(msg.header.stamp))
        self.waiting, self.waiting_since = msg, time.monotonic()
        self._try_command()

    def _inputs_complete(self, msg: UavState) -> bool:
        if msg.plan_id >= 0 and msg.plan_id not in self.plans:
            return False
        if not self.get_parameter("wait_for_neighbours").value:
            return True
        stamp_ns = _nanoseconds(msg.header.stamp)
        return all(self.neighbour_stamps.get(n, -1) >= stamp_ns for n in self.agent.neighbour_ids)

    def _try_command(self) -> None:
        msg = self.waiting
        if msg is None:
            return
        if not self._inputs_complete(msg):
            if time.monotonic() - self.waiting_since <= float(self.get_parameter("sync_timeout").value):
                return
            self.sync_timeouts += 1
            self.get_logger().warn(f"commanding t={_seconds(msg.header.stamp):.2f} s without every input "
                                   f"(neighbour states or plan {msg.plan_id}); {self.sync_timeouts} so far",
                                   throttle_duration_sec=5.0)
        self.waiting = None
        self._command_for(msg)

    def _command_for(self, msg: UavState) -> None:
        stamp = _seconds(msg.header.stamp)
        if not self.agent.on_own_state(stamp, _xyz(msg.position), _xyz(msg.velocity)):
            self.get_logger().warn("dropped a non-finite own state", throttle_duration_sec=5.0)
            return
        if msg.plan_id >= 0 and msg.plan_id != self.applied_plan and msg.plan_id in self.plans:
            self._apply_plan(msg.plan_id, stamp)
        self.holding = False
        self.arrived = msg.mode in (UavState.MODE_ARRIVED, UavState.MODE_COLLIDED)
        command = None if self.arrived else self.agent.command(stamp)
        out = None
        if command is not None:
            out = AccelStamped()
            out.header.stamp = msg.header.stamp
            out.header.frame_id = "world"
            out.accel.linear.x, out.accel.linear.y, out.accel.linear.z = map(float, command.acceleration)
            self.command_pub.publish(out)
            self.last_command = (_nanoseconds(msg.header.stamp), out)
        if stamp >= self.next_status:  # (the period starts with the first command, wherever start-up was)
            if command is not None or self.arrived:
                self.next_status = stamp + float(self.get_parameter("status_period").value)
            self._publish_status(msg.header.stamp, command, msg.mode)

    def _publish_status(self, stamp, command, mode: int) -> None:
        dropped = self.agent.dropped
        status = FormationStatus(
            uav_id=self.uav_id, consensus_delay=float(self.agent.link.tau),
            mode=UavState.MODE_HOLDING if self.holding else mode,
            formation_error=float(command.formation_error) if command else float("nan"),
            velocity_disagreement=float(command.velocity_disagreement) if command else float("nan"),
            neighbours_heard=list(command.neighbours_heard) if command else [],
            dropped_invalid=dropped["invalid"], dropped_unknown_id=dropped["unknown_id"],
            dropped_stale=dropped["stale"], dropped_injected_loss=dropped["injected_loss"],
            plans_rejected=dropped["plans_rejected"])
        status.header.stamp = stamp
        self.status_pub.publish(status)

    def _watchdog(self) -> None:
        self._try_command()  # the sync timeout
        silent = time.monotonic() - self.last_state_wall
        if not self.holding and silent > float(self.get_parameter("state_timeout").value):
            self.holding = True
            self.get_logger().warn("no own state: holding (no commands) until the world is back")
            self._publish_status(self.get_clock().now().to_msg(), None, UavState.MODE_HOLDING)


def _spin(nodes: list[Node]) -> None:
    executor = SingleThreadedExecutor()
    for node in nodes:
        executor.add_node(node)
    try:
        executor.spin()
    except Exception:  # rclpy may fail to take a message while the context shuts down
        if rclpy.ok():
            raise
    finally:
        topics.bound_teardown()  # covers destroying the nodes, the rclpy shutdown and the exit
        for node in nodes:
            node.destroy_node()


def run(args: list[str] | None = None) -> int:
    """Entry point for one agent or (``--group ids``) several in one process."""
    argv = sys.argv if args is None else args
    ros_args = rclpy.utilities.remove_ros_args(argv)[1:]
    parser = argparse.ArgumentParser(prog="agent_node")
    parser.add_argument("--group", default=None, help="comma-separated UAV ids to run in this process")
    options = parser.parse_args(ros_args)
    group = None
    if options.group is not None:
        try:
            group = [int(i) for i in options.group.split(",")]
        except ValueError:
            parser.error(f"--group: expected comma-separated integers, got {options.group!r}")
        if not group or min(group) < 0 or len(set(group)) != len(group):
            parser.error("--group: ids must be distinct integers >= 0")
    rclpy.init(args=argv)
    try:
        nodes = [AgentNode(uav_id) for uav_id in group] if group else [AgentNode()]
        _spin(nodes)
    except ConfigError as error:
        print(f"agent_node: {error}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


def main(args: list[str] | None = None) -> None:
    sys.exit(run(args))


if __name__ == "__main__":
    main()

"""agent node: one UAV's formation controller under /uavN (thin wrapper over FormationAgent).

Subscribes to the swarm plan (its own path and the neighbours' references), its own state, its
graph neighbours' states and, for a follower with the reference ``leader``, the leader's state;
publishes the commanded acceleration (/uavN/cmd_accel, stamped with the state it answers) once
per own-state stamp, and its formation status. With no own state for
``state_timeout`` wall seconds (world gone) it holds: it reports MODE_HOLDING until states return.
Its time is the stamps of its inputs (it reads no clock; ``use_sim_time`` does not matter to it).

The command for stamp t uses only messages stamped at or before t, whatever order they arrived
in: it is computed once the own state of t, the state of t of every graph neighbour
(``wait_for_neighbours``) and the plan in force at t (the state's ``plan_id``) are all there, or
after ``sync_timeout`` wall seconds with what has arrived (counted, warned). A plan takes effect
at the first own state that names it (the world decides the instant); a repeated state (the
world's start-up heartbeat) gets the same command again.

``agent_node --group 0,1,2 --ros-args ...`` runs several agents in one process and executor
(one DDS participant), for large swarms; each keeps its own node name /uavN/agent, and the
states are subscribed once per process (agent_io.StateRouter). For large swarms the process can
also trade the per-UAV topics for the world's batched ones (the per-message cost of DDS is most
of the control loop's CPU): ``state_input: swarm_states`` takes every state of a control instant
from one swarm_msgs/SwarmState on /swarm/states, and ``command_output: swarm_commands`` sends
the process's commands of one state stamp as one swarm_msgs/SwarmCommand on /swarm/commands and
the formation statuses due then as one swarm_msgs/FormationStatusArray on
/swarm/formation_status, once every agent of the process has answered that stamp
(agent_io.CommandBatch; a batch still incomplete ``sync_timeout`` wall seconds after its first
command goes out as it is); /uavN/formation_status then goes out only while someone subscribes
to it (bags, the probe, ``ros2 topic echo``). The launcher uses both for grouped agents; a single
agent keeps the per-UAV topics (the standard interface).

Standard interfaces (``state_input: odometry``): the own and the neighbours' states come from
nav_msgs/Odometry on /uavN/odom (remappable with ``--ros-args -r /uav3/odom:=/robot3/odom``):
position in the world ENU frame named ``world_frame`` (metres), twist in the child (body) frame
rotated into the world by the pose's attitude (REP 105), stamps in simulated time. Odometry
carries no mode or plan id: the UAV counts as flying, and a new plan takes effect at the first own
odometry after it arrived. With ``velocity_setpoint`` the agent also publishes
geometry_msgs/TwistStamped on /uavN/cmd_vel: v + a·``setpoint_horizon`` in the world frame, for
autopilots that take velocities.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelStamped, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter

import swarm_topics as topics
from swarm_msgs.msg import FormationStatus, UavState
from uav_agent.agent_core import AgentCommand, FormationAgent, LinkSettings
from uav_agent.agent_io import CommandBatch, PlanStore, StateRouter, StateSample, nanoseconds, seconds
from uav_agent.consensus_cli import ConfigError, load_config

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


RUNTIME_SETTINGS = ("wait_for_neighbours", "sync_timeout", "status_period", "setpoint_horizon", "state_timeout")
STATE_INPUTS = ("swarm", "swarm_states", "odometry")
COMMAND_OUTPUTS = ("uav", "swarm_commands")


class AgentNode(Node):
    """ROS wrapper of one FormationAgent."""

    def __init__(self, uav_id: int | None = None, router: StateRouter | None = None,
                 batch: CommandBatch | None = None, plan_store: PlanStore | None = None) -> None:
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
        self.declare_parameter("state_input", "swarm", ParameterDescriptor(
            description="Where states come from: swarm (swarm_msgs/UavState on /uavN/state) | swarm_states "
                        "(swarm_msgs/SwarmState on /swarm/states) | odometry (nav_msgs/Odometry on /uavN/odom)",
            read_only=True))
        self.declare_parameter("command_output", "uav", ParameterDescriptor(
            description="Where commands go: uav (geometry_msgs/AccelStamped on /uavN/cmd_accel) | swarm_commands "
                        "(one swarm_msgs/SwarmCommand per process and stamp on /swarm/commands)", read_only=True))
        self.declare_parameter("world_frame", "world", ParameterDescriptor(
            description="Odometry input: the header frame_id states must be given in ('' accepts any)",
            read_only=True))
        self.declare_parameter("velocity_setpoint", False, ParameterDescriptor(
            description="Also publish geometry_msgs/TwistStamped velocity setpoints on /uavN/cmd_vel", read_only=True))
        self.declare_parameter("setpoint_horizon", 0.1, ParameterDescriptor(
            description="Velocity setpoint = v + a * horizon, s (> 0)"))
        defaults = LinkSettings()
        for name, (field, description) in LINK_PARAMETERS.items():
            default = -1.0 if name == "communication_delay" else float(getattr(defaults, field))
            self.declare_parameter(name, default, ParameterDescriptor(description=description))
        self.uav_id = int(self.get_parameter("uav_id").value)
        self.state_input = str(self.get_parameter("state_input").value)
        if self.state_input not in STATE_INPUTS:
            raise ConfigError(f"parameter state_input: {self.state_input!r} is not one of {', '.join(STATE_INPUTS)}")
        command_output = str(self.get_parameter("command_output").value)
        if command_output not in COMMAND_OUTPUTS:
            raise ConfigError(f"parameter command_output: {command_output!r} is not one of "
                              f"{', '.join(COMMAND_OUTPUTS)}")
        self.world_frame = str(self.get_parameter("world_frame").value)
        self.config = load_config(self.get_parameter("formation_config").value)
        self.agent = FormationAgent(self.uav_id, self.config, self._link_settings({}),
                                    seed=int(self.get_parameter("seed").value))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._read_settings)
        self._read_settings()
        self.holding = True
        self.last_state_wall = -math.inf
        self.next_status = 0.0
        self.arrived = False
        self.plan_store = plan_store or PlanStore()
        self.plans = self.plan_store.plans  # {plan id: {uav id: (times, waypoints)}}, shared by the process
        self.applied_plan: int | None = None
        self.waiting: StateSample | None = None  # own state whose command waits for its inputs
        self.waiting_since = 0.0
        self.own_stamp = -math.inf  # s, newest own state seen
        self.own_stamp_msg = Time()  # the same as a stamp: the agent's time (it reads no clock)
        self.neighbour_stamps: dict[int, int] = {}  # ns, newest state seen per neighbour
        self.last_command: tuple[int, tuple[Time, tuple[float, float, float], np.ndarray]] | None = None
        # (stamp ns, (stamp, acceleration, own velocity)) of the last command sent
        self.sync_timeouts = 0

        self.batch = (batch or CommandBatch()) if command_output == "swarm_commands" else None
        if self.batch is not None:
            self.batch.join(self, self.uav_id)
        self.command_pub = self.create_publisher(AccelStamped, topics.uav_command(self.uav_id), topics.CONTROL_QOS) \
            if self.batch is None else None
        self.status_pub = self.create_publisher(FormationStatus, topics.uav_formation_status(self.uav_id),
                                                topics.STATUS_QOS)
        self.velocity_pub = self.create_publisher(TwistStamped, topics.uav_velocity_command(self.uav_id),
                                                  topics.CONTROL_QOS) \
            if self.get_parameter("velocity_setpoint").value else None
        router = (router or StateRouter()) if self.state_input != "odometry" else None
        for uav_id in (self.uav_id, *self.agent.input_ids):
            handle = self._on_own_state if uav_id == self.uav_id else self._on_neighbour_state
            if router is not None:
                router.listen(self, uav_id, handle, batched=self.state_input == "swarm_states")
            else:
                self.create_subscription(Odometry, topics.uav_odom(uav_id),
                                         lambda msg, uav_id=uav_id, handle=handle: self._on_odometry(uav_id, msg,
                                                                                                     handle),
                                         topics.ODOMETRY_INPUT_QOS)
        self.plan_store.listen(self, self._try_command)
        self.create_timer(0.1, self._watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _link_settings(self, changes: dict) -> LinkSettings:
        values = {}
        for name, (field, _) in LINK_PARAMETERS.items():
            value = float(changes.get(name, self.get_parameter(name).value))
            if name == "communication_delay" and value < 0:
                value = self.config.tau
            values[field] = value
        return LinkSettings(**values)

    def _read_settings(self, _params: list | None = None) -> None:
        """The parameters read at every state, as plain values (refreshed after each accepted change)."""
        self.settings = {name: self.get_parameter(name).value for name in RUNTIME_SETTINGS}

    def _on_set_parameters(self, params: list) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in LINK_PARAMETERS}
        for name in ("state_timeout", "status_period", "sync_timeout", "setpoint_horizon"):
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

    def _apply_plan(self, plan_id: int, now: float) -> None:
        """Make ``plan_id`` the plan flown from ``now`` (own path re-anchored at the current position)."""
        paths = self.plans[plan_id]
        self.applied_plan = plan_id
        if self.uav_id not in paths \
                or not self.agent.set_plan(plan_id, self.plan_store.timed(plan_id, self.agent.link.blend_time)) \
                or not self.agent.set_own_path(*paths[self.uav_id], now):
            self.get_logger().warn(f"rejected swarm plan {plan_id} (malformed or without UAV {self.uav_id})",
                                   throttle_duration_sec=5.0)

    def _on_odometry(self, uav_id: int, msg: Odometry, handle) -> None:
        """Translate an odometry message into a state sample (dropped and counted if unusable)."""
        if self.world_frame and msg.header.frame_id != self.world_frame:
            reason = f"frame {msg.header.frame_id!r} is not {self.world_frame!r}"
        else:
            try:
                handle(StateSample.from_odometry(uav_id, msg, max(self.plans, default=-1)))
                return
            except ValueError as error:
                reason = str(error)
        self.agent.dropped["invalid"] += 1
        self.get_logger().warn(f"dropped odometry of UAV {uav_id} ({reason})", throttle_duration_sec=5.0)

    def _on_neighbour_state(self, msg: StateSample) -> None:
        if msg.uav_id in self.agent.histories:
            self.neighbour_stamps[msg.uav_id] = max(self.neighbour_stamps.get(msg.uav_id, -1),
                                                    nanoseconds(msg.stamp))
        stamp = seconds(msg.stamp)
        now = self.own_stamp if math.isfinite(self.own_stamp) else stamp
        reason = self.agent.on_neighbour_state(msg.uav_id, stamp, msg.position, msg.velocity, now, msg.mode)
        if reason is not None and reason != "injected_loss":
            self.get_logger().warn(f"dropped neighbour state ({reason})", throttle_duration_sec=5.0)
        self._try_command()

    def _on_own_state(self, msg: StateSample) -> None:
        if msg.uav_id != self.uav_id:
            self.agent.dropped["unknown_id"] += 1
            self.get_logger().warn("dropped own state with a foreign uav_id", throttle_duration_sec=5.0)
            return
        stamp_ns = nanoseconds(msg.stamp)
        self.last_state_wall = time.monotonic()
        if self.last_command is not None and stamp_ns <= self.last_command[0]:
            if stamp_ns == self.last_command[0]:
                self._publish_command(*self.last_command[1])  # the world asks again (start-up heartbeat)
            return
        if seconds(msg.stamp) > self.own_stamp:
            self.own_stamp, self.own_stamp_msg = seconds(msg.stamp), msg.stamp
        self.waiting, self.waiting_since = msg, time.monotonic()
        self._try_command()

    def _inputs_complete(self, msg: StateSample) -> bool:
        if msg.plan_id >= 0 and msg.plan_id not in self.plans:
            return False
        if not self.settings["wait_for_neighbours"]:
            return True
        stamp_ns = nanoseconds(msg.stamp)
        return all(self.neighbour_stamps.get(n, -1) >= stamp_ns for n in self.agent.input_ids)

    def _try_command(self) -> None:
        msg = self.waiting
        if msg is None:
            return
        if not self._inputs_complete(msg):
            if time.monotonic() - self.waiting_since <= float(self.settings["sync_timeout"]):
                return
            self.sync_timeouts += 1
            self.get_logger().warn(f"commanding t={seconds(msg.stamp):.2f} s without every input "
                                   f"(neighbour states or plan {msg.plan_id}); {self.sync_timeouts} so far",
                                   throttle_duration_sec=5.0)
        self.waiting = None
        self._command_for(msg)

    def _command_for(self, msg: StateSample) -> None:
        stamp = seconds(msg.stamp)
        if not self.agent.on_own_state(stamp, msg.position, msg.velocity):
            self.get_logger().warn("dropped a non-finite own state", throttle_duration_sec=5.0)
            return
        if msg.plan_id >= 0 and msg.plan_id != self.applied_plan and msg.plan_id in self.plans:
            self._apply_plan(msg.plan_id, stamp)
        self.holding = False
        self.arrived = msg.mode in (UavState.MODE_ARRIVED, UavState.MODE_COLLIDED)
        command = None if self.arrived else self.agent.command(stamp)
        status = None
        if stamp >= self.next_status:  # (the period starts with the first command, wherever start-up was)
            if command is not None or self.arrived:
                self.next_status = stamp + float(self.settings["status_period"])
            status = self._status(msg.stamp, command, msg.mode)
        if command is not None:
            acceleration = tuple(map(float, command.acceleration))
            self.last_command = (nanoseconds(msg.stamp), (msg.stamp, acceleration, msg.velocity))
            self._publish_command(msg.stamp, acceleration, msg.velocity, status)
        elif self.batch is not None:
            self.batch.answer(self.uav_id, msg.stamp, None, status)
        if status is not None:
            self._publish_status(status)

    def _publish_command(self, stamp: Time, acceleration: tuple[float, float, float], velocity: np.ndarray,
                         status: FormationStatus | None = None) -> None:
        """The command answering the state of ``stamp`` (and the velocity setpoint from that state's
        velocity); a batch takes the status due with it."""
        if self.batch is not None:
            self.batch.answer(self.uav_id, stamp, acceleration, status)
        else:
            out = AccelStamped()
            out.header.stamp = stamp
            out.header.frame_id = self.world_frame or "world"
            out.accel.linear.x, out.accel.linear.y, out.accel.linear.z = acceleration
            self.command_pub.publish(out)
        if self.velocity_pub is not None:
            setpoint = TwistStamped()
            setpoint.header.stamp = stamp
            setpoint.header.frame_id = self.world_frame or "world"
            horizon = float(self.settings["setpoint_horizon"])
            setpoint.twist.linear.x, setpoint.twist.linear.y, setpoint.twist.linear.z = \
                map(float, velocity + np.asarray(acceleration) * horizon)
            self.velocity_pub.publish(setpoint)

    def _status(self, stamp: Time, command: AgentCommand | None, mode: int) -> FormationStatus:
        dropped = self.agent.dropped
        status = FormationStatus(
            uav_id=self.uav_id, consensus_delay=float(self.agent.link.tau),
            mode=UavState.MODE_HOLDING if self.holding else mode,
            formation_error=float(command.formation_error) if command else float("nan"),
            velocity_disagreement=float(command.velocity_disagreement) if command else float("nan"),
            neighbours_heard=list(command.neighbours_heard) if command else [],
            leader_heard=bool(command.leader_heard) if command else False,
            dropped_invalid=dropped["invalid"], dropped_unknown_id=dropped["unknown_id"],
            dropped_stale=dropped["stale"], dropped_injected_loss=dropped["injected_loss"],
            plans_rejected=dropped["plans_rejected"])
        if command:
            status.plan_deviation.x, status.plan_deviation.y, status.plan_deviation.z = map(float,
                                                                                        command.plan_deviation)
        else:
            status.plan_deviation.x = status.plan_deviation.y = status.plan_deviation.z = float("nan")
        status.header.stamp = stamp
        return status

    def _publish_status(self, status: FormationStatus) -> None:
        """On /uavN/formation_status (batched: only while someone subscribes; the batch sends it)."""
        if self.batch is None or self.status_pub.get_subscription_count():
            self.status_pub.publish(status)

    def _watchdog(self) -> None:
        self._try_command()  # the sync timeout
        if self.batch is not None:
            self.batch.flush_stale(float(self.settings["sync_timeout"]))
        silent = time.monotonic() - self.last_state_wall
        if not self.holding and silent > float(self.settings["state_timeout"]):
            self.holding = True
            self.get_logger().warn("no own state: holding (no commands) until the world is back")
            status = self._status(self.own_stamp_msg, None, UavState.MODE_HOLDING)  # (since that state)
            if self.batch is not None:
                self.batch.send_statuses([status])
            self._publish_status(status)


def _spin(nodes: list[Node], stopping) -> None:
    try:
        topics.spin(nodes, stopping)
    finally:
        topics.exit_after_stop(stopping)  # a clean stop ends here: no DDS teardown (it can hang)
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
    with topics.node_process() as stopping:
        topics.init(argv)
        try:
            if not stopping.is_set():
                router, batch, plan_store = StateRouter(), CommandBatch(), PlanStore()
                nodes = [AgentNode(uav_id, router, batch, plan_store) for uav_id in group] if group \
                    else [AgentNode()]
                _spin(nodes, stopping)
        except ConfigError as error:
            if stopping.is_set():
                return 0
            print(f"agent_node: {error}", file=sys.stderr)
            return 2
        finally:
            rclpy.try_shutdown()
    return 0


def main(args: list[str] | None = None) -> None:
    sys.exit(run(args))


if __name__ == "__main__":
    main()

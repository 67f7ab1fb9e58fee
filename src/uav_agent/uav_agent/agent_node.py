"""agent node: one UAV's formation controller under /uavN (thin wrapper over FormationAgent).

Subscribes to the swarm plan, its own state, its graph neighbours' states and, for a follower with
the reference ``leader``, the leader's state; publishes the commanded acceleration
(/uavN/cmd_accel, stamped with the state it answers) once per own-state stamp, and its formation
status. Its time is the stamps of its inputs (``use_sim_time`` does not matter to it). When it
answers is uav_agent.input_sync's decision: for stamp t once the own state, every graph
neighbour's state of t (``wait_for_neighbours``) and the plan the state names are in, or after
``sync_timeout`` wall s with what has arrived; without own states for ``state_timeout`` wall s
(world gone) it holds (MODE_HOLDING). Parameters: uav_agent.agent_parameters.

``--group 0,1,2`` runs several agents in one process and executor (one DDS participant), each
named /uavN/agent; states and the plan are subscribed once per process (agent_io.StateRouter,
PlanStore). For large swarms (DDS's per-message cost is most of the control loop's CPU)
``state_input: swarm_states`` takes a control instant's states from one swarm_msgs/SwarmState on
/swarm/states and ``command_output: swarm_commands`` sends the process's commands and statuses of
a stamp as one swarm_msgs/SwarmCommand on /swarm/commands and one FormationStatusArray on
/swarm/formation_status (uav_agent.batch_completion decides when; /uavN/formation_status then goes
out only while someone subscribes). The launcher batches grouped agents; a single one keeps the
per-UAV topics.

The safety filter (``safety_filter``, uav_agent.safety_filter) takes every UAV's state from
/swarm/states, one subscription per process, through the agent's link emulation; on the per-UAV
topics an own state of stamp t also waits for the /swarm/states of t (lockstep runs stay
reproducible). With odometry input (a foreign stack) it takes /swarm/states when someone
publishes it, and the graph neighbours' odometry.

Standard interfaces (``state_input: odometry``): nav_msgs/Odometry on /uavN/odom (remappable):
position in the world ENU frame ``world_frame``, body-frame twist rotated by the attitude (REP 105),
stamps in simulated time; the UAV counts as flying, and a new plan takes effect at the first own
odometry after it. ``velocity_setpoint`` adds geometry_msgs/TwistStamped v + a·``setpoint_horizon``
on /uavN/cmd_vel, for autopilots that take velocities.
"""

from __future__ import annotations

import functools
import sys
import time
from collections.abc import Callable
from functools import partial

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter

import swarm_topics as topics
from swarm_msgs.msg import FormationStatus, UavState
from swarm_node import lifecycle
from swarm_node.ros_parameters import declare
from uav_agent import agent_io
from uav_agent.agent_core import AgentCommand, FormationAgent, LinkSettings
from uav_agent.agent_io import CommandBatch, PlanStore, StateRouter, StateSample
from uav_agent.agent_parameters import PARAMETERS, delay_error, link_values, parse_group, safety_values
from uav_agent.batch_completion import Acceleration
from uav_agent.formation_config import load_config
from uav_agent.input_sync import InputSync, OwnState
from uav_agent.safety_filter import Hazards, SafetyFilter, SafetySettings
from world_sim.dynamics import FixedWingModel, FixedWingParams
from world_sim.messages import nanoseconds_of, seconds_of
from world_sim.scenario import Scenario, load_scenario

WATCHDOG_PERIOD = 0.1  # wall s between checks of the sync timeout, stale batches and a silent world
LastCommand = tuple[Time, Acceleration, np.ndarray]  # stamp, acceleration, own velocity (for the setpoint)
_wall = time.monotonic  # the node's one reading of the wall clock (s), passed into InputSync and the batch
TRAFFIC_INPUT = -1  # InputSync's pseudo input: the /swarm/states of the stamp (the safety filter's traffic)


@functools.cache
def _scenario(path: str) -> Scenario:
    """The scenario of the safety filter, loaded once per process (grouped agents share it)."""
    return load_scenario(path)


class AgentNode(Node):
    """ROS wrapper of one FormationAgent: translates messages and parameters, InputSync decides when to answer."""

    def __init__(self, uav_id: int | None = None, router: StateRouter | None = None,
                 batch: CommandBatch | None = None, plan_store: PlanStore | None = None) -> None:
        namespace = topics.uav_namespace(uav_id) if uav_id is not None else None
        overrides = [Parameter("uav_id", value=uav_id)] if uav_id is not None else []
        super().__init__("agent", namespace=namespace, parameter_overrides=overrides)
        values = declare(self, PARAMETERS, cross_check=delay_error)
        self.uav_id, self.world_frame = int(values["uav_id"]), str(values["world_frame"])
        self.config = load_config(values["formation_config"])
        self.agent = FormationAgent(self.uav_id, self.config, LinkSettings(**link_values(values, self.config.tau)),
                                    seed=int(values["seed"]))
        self.plan_store = plan_store or PlanStore()
        self.plans = self.plan_store.plans  # {plan id: {uav id: (times, waypoints)}}, shared by the process
        self.applied_plan: int | None = None
        state_input = values["state_input"]
        # the /swarm/states of the stamp is waited for on the per-UAV topics of this project's world; with odometry
        # (a foreign stack) it is taken when someone publishes it, and the neighbours' odometry is traffic too
        traffic_input = (TRAFFIC_INPUT,) if values["safety_filter"] and state_input == "swarm" else ()
        self.odometry_traffic = bool(values["safety_filter"]) and state_input == "odometry"
        self.sync: InputSync[StateSample, LastCommand] = InputSync(
            tuple(self.agent.input_ids) + traffic_input, plan_known=lambda plan_id: plan_id in self.plans)
        self.vehicle = FixedWingModel(FixedWingParams(
            climb_min=float(values["climb_rate_min"]), climb_max=float(values["climb_rate_max"]),
            cruise_speed=_scenario(values["scenario"]).cruise_speed)) if values["scenario"] else None
        if values["safety_filter"] and self.vehicle is None:
            raise ValueError("parameter safety_filter: needs the parameter scenario (the world's scenario file)")
        self._apply_settings(values)
        self.add_post_set_parameters_callback(lambda _params: self._apply_settings(
            {name: self.get_parameter(name).value for name in PARAMETERS}))

        batch = (batch or CommandBatch()) if values["command_output"] == "swarm_commands" else None
        self.out = agent_io.AgentOutputs(self, self.uav_id, batch, bool(values["velocity_setpoint"]),
                                         self.world_frame or "world")
        router = router or StateRouter()
        if values["safety_filter"]:
            router.listen_swarm(self, self._on_swarm_states, self._on_obstacles)
        for uav_id in (self.uav_id, *self.agent.input_ids):
            handle = self._on_own_state if uav_id == self.uav_id else self._on_neighbour_state
            if state_input != "odometry":
                router.listen(self, uav_id, handle, batched=state_input == "swarm_states")
            else:
                self.create_subscription(Odometry, topics.uav_odom(uav_id), partial(self._on_odometry, uav_id, handle),
                                         topics.ODOMETRY_INPUT_QOS)
        self.plan_store.listen(self, lambda: self._try_command(_wall()))
        self.create_timer(WATCHDOG_PERIOD, self._watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _apply_settings(self, values: dict) -> None:
        """The parameters that take effect at once, at start-up and after every accepted set."""
        self.sync.configure(values["wait_for_neighbours"], values["sync_timeout"], values["state_timeout"],
                            values["status_period"])
        self.setpoint_horizon = float(values["setpoint_horizon"])
        self.agent.link = LinkSettings(**link_values(values, self.config.tau))
        safety = None
        if values["safety_filter"] and self.vehicle is not None:
            scenario = _scenario(values["scenario"])
            settings = SafetySettings(**safety_values(values))
            safety = SafetyFilter(Hazards.of(scenario, self.uav_id), self.vehicle, settings,
                                  float(values["control_period"]), self.uav_id)
            if self.agent.safety is not None:  # the counts run on across a change of the settings
                safety.commands, safety.changes = self.agent.safety.commands, self.agent.safety.changes
                safety.fallbacks = self.agent.safety.fallbacks
        self.agent.enable_safety(safety, float(values["safety_traffic_timeout"]))

    def _on_swarm_states(self, stamp: Time, ids: np.ndarray, positions: np.ndarray, velocities: np.ndarray,
                         modes: np.ndarray) -> None:
        """Every UAV's state of one stamp: the safety filter's traffic (before any own state of it is answered)."""
        self.agent.on_swarm_states(seconds_of(stamp), ids, positions, velocities, modes)
        self.sync.neighbour_state(TRAFFIC_INPUT, nanoseconds_of(stamp))
        self._try_command(_wall())

    def _on_obstacles(self, stamp: Time, centres: np.ndarray, velocities: np.ndarray, radii: np.ndarray) -> None:
        self.agent.on_obstacles(seconds_of(stamp), centres, velocities, radii)

    def _on_odometry(self, uav_id: int, handle: Callable[[StateSample], None], msg: Odometry) -> None:
        """Translate an odometry message into a state sample (dropped and counted if unusable)."""
        try:
            sample = StateSample.from_odometry(uav_id, msg, max(self.plans, default=-1), self.world_frame)
        except ValueError as error:
            self.agent.dropped["invalid"] += 1
            self.get_logger().warn(f"dropped odometry of UAV {uav_id} ({error})", throttle_duration_sec=5.0)
            return
        handle(sample)

    def _on_neighbour_state(self, msg: StateSample) -> None:
        self.sync.neighbour_state(msg.uav_id, nanoseconds_of(msg.stamp))
        if self.odometry_traffic:
            self.agent.on_swarm_states(seconds_of(msg.stamp), np.array([msg.uav_id]), msg.position[None],
                                       msg.velocity[None], np.array([msg.mode]))
        stamp, newest = seconds_of(msg.stamp), self.sync.newest_own
        now = seconds_of(newest.stamp) if newest is not None else stamp  # the agent's time: its newest own stamp
        reason = self.agent.on_neighbour_state(msg.uav_id, stamp, msg.position, msg.velocity, now, msg.mode)
        if reason is not None and reason != "injected_loss":
            self.get_logger().warn(f"dropped neighbour state ({reason})", throttle_duration_sec=5.0)
        self._try_command(_wall())

    def _on_own_state(self, msg: StateSample) -> None:
        if msg.uav_id != self.uav_id:
            self.agent.dropped["unknown_id"] += 1
            self.get_logger().warn("dropped own state with a foreign uav_id", throttle_duration_sec=5.0)
            return
        wall = _wall()
        answer = self.sync.own_state(msg, nanoseconds_of(msg.stamp), msg.plan_id, wall)
        if answer is OwnState.REPEAT and self.sync.last_command is not None:
            stamp, acceleration, velocity = self.sync.last_command  # the world asks again (start-up heartbeat)
            self.out.command(stamp, acceleration, velocity, self.setpoint_horizon, wall)
        elif answer is OwnState.WAITING:
            self._try_command(wall)

    def _try_command(self, wall: float) -> None:
        """Answer the waiting own state if InputSync says it is due: command, status, or both."""
        due = self.sync.due(wall)
        if due is None:
            return
        msg, complete = due
        stamp = seconds_of(msg.stamp)
        if not complete:
            self.get_logger().warn(f"commanding t={stamp:.2f} s without every input (neighbour states or plan "
                                   f"{msg.plan_id}); {self.sync.sync_timeouts} so far", throttle_duration_sec=5.0)
        if not self.agent.on_own_state(stamp, msg.position, msg.velocity):
            self.get_logger().warn("dropped a non-finite own state", throttle_duration_sec=5.0)
            return
        plan_id = msg.plan_id
        if plan_id >= 0 and plan_id != self.applied_plan and plan_id in self.plans:  # the plan takes effect now
            self.applied_plan, paths = plan_id, self.plan_store.timed(plan_id, self.agent.link.blend_time)
            if not self.agent.fly_plan(plan_id, paths, self.plans[plan_id].get(self.uav_id), stamp):
                self.get_logger().warn(f"rejected swarm plan {plan_id} (malformed or without UAV {self.uav_id})",
                                       throttle_duration_sec=5.0)
        self.sync.answering()
        arrived = msg.mode in (UavState.MODE_ARRIVED, UavState.MODE_COLLIDED)
        command = None if arrived else self.agent.command(stamp)
        status = self._status(msg.stamp, command, msg.mode) \
            if self.sync.status_due(stamp, command is not None or arrived) else None
        if command is not None:
            if command.safety is not None and command.safety.fallback:  # to /rosout, as the status line shows it
                self.get_logger().warn(f"t={stamp:.1f} s: safety filter fallback (nearest limit: "
                                       f"{command.safety.binding or 'unknown'}): no command kept every margin",
                                       throttle_duration_sec=1.0)
            x, y, z = map(float, command.acceleration)
            acceleration = (x, y, z)
            self.sync.commanded(nanoseconds_of(msg.stamp), (msg.stamp, acceleration, msg.velocity))
            self.out.command(msg.stamp, acceleration, msg.velocity, self.setpoint_horizon, wall, status)
        else:
            self.out.no_command(msg.stamp, status, wall)
        if status is not None:
            self.out.status(status)

    def _status(self, stamp: Time, command: AgentCommand | None, mode: int) -> FormationStatus:
        """The formation status of an answer (or of holding)."""
        safety, tally = self.agent.safety, None
        if safety is not None:
            tally = agent_io.SafetyTally(safety.commands, safety.changes, safety.fallbacks,
                                         self.agent.safety_peak_deviation, self.agent.last_fallback)
        return agent_io.formation_status(self.uav_id, stamp, command, mode, self.agent.dropped, self.agent.link.tau,
                                         tally)

    def _watchdog(self) -> None:
        wall = _wall()
        self._try_command(wall)  # the sync timeout
        self.out.flush_stale(self.sync.sync_timeout, wall)
        if self.sync.starts_holding(wall):
            self.get_logger().warn("no own state: holding (no commands) until the world is back")
            newest = self.sync.newest_own  # stamped with the newest own state (the agent's time)
            self.out.status(self._status(newest.stamp if newest is not None else Time(), None, UavState.MODE_HOLDING),
                            holding=True)


def run(args: list[str] | None = None) -> int:
    """Entry point for one agent or (``--group ids``) several in one process."""
    argv = sys.argv if args is None else args
    group = parse_group(rclpy.utilities.remove_ros_args(argv)[1:])
    with lifecycle.node_process() as stopping:
        lifecycle.init(argv)
        try:
            if stopping.is_set():
                return 0
            try:
                shared = StateRouter(), CommandBatch(), PlanStore()  # (used only by the agents that need them)
                nodes = [AgentNode(uav_id, *shared) for uav_id in group] if group else [AgentNode(None, *shared)]
            except ValueError as error:  # a bad parameter, formation file or uav_id: the message names it
                if stopping.is_set():
                    return 0
                print(f"agent_node: {error}", file=sys.stderr)
                return 2
            try:
                lifecycle.spin(nodes, stopping)
            finally:
                lifecycle.exit_after_stop(stopping)  # a clean stop ends here: no DDS teardown (it can hang)
                lifecycle.bound_teardown()  # covers destroying the nodes, the rclpy shutdown and the exit
                for node in nodes:
                    node.destroy_node()
        finally:
            rclpy.try_shutdown()
    return 0


def main(args: list[str] | None = None) -> None:
    """``ros2 run uav_agent agent_node``: exits with run's code."""
    sys.exit(run(args))


if __name__ == "__main__":
    main()

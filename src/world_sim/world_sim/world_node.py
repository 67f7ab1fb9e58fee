"""world_sim node: integrates the swarm, publishes /clock, states, odometry, obstacles, safety
events and RViz markers; takes acceleration commands from the agents (geometry_msgs/AccelStamped
on /uavN/cmd_accel, or a process's agents together as one swarm_msgs/SwarmCommand on
/swarm/commands; unknown ids and non-finite values dropped, counted, warned: command_intake).

The states of a control instant go out as one swarm_msgs/SwarmState on /swarm/states (taken by the
run monitor, the planner and grouped agents) and, while someone subscribes to it, as the
swarm_msgs/UavState of each UAV on /uavN/state (single agents, recorders, foreign nodes, the
``ros2`` CLI); nav_msgs/Odometry likewise only while subscribed. Publishing is most of the
control loop's CPU (measured), and a message nobody takes costs it all the same.

The clock stays at 0 until the plan is out, every agent has commanded and the nodes of
``start_after_subscribers`` take the states (start_up). ``stepping`` (stepping): ``lockstep``
advances by ``control_period`` when lockstep.LockstepGate lets it, at most at ``real_time_factor``
(0: no cap), so that the outcome does not depend on speed or load; ``free`` advances
real_time_factor x ``tick_period`` per wall tick. Every state carries the plan in force. This module
only translates: the decisions are in the pure classes it feeds (world_setup builds them).
"""

from __future__ import annotations

import sys
import time
from functools import partial
from pathlib import Path

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

import swarm_topics as topics
from swarm_msgs.msg import ObstacleSet, PlannerSync, SwarmCommand, SwarmEvent, SwarmPlan, UavState
from swarm_node import lifecycle
from swarm_node.parameters import ParameterError
from swarm_node.ros_parameters import declare
from world_sim import markers
from world_sim.health import event_warning
from world_sim.lockstep import PendingPlan
from world_sim.messages import nanoseconds_of, obstacle_set, plan_events, swarm_event, time_msg, world_diagnostics
from world_sim.scenario import ScenarioError
from world_sim.start_up import Poll
from world_sim.state_output import StateOutput
from world_sim.world_parameters import PARAMETERS, cross_check
from world_sim.world_setup import WorldSetup


def _now() -> float:
    """The wall clock (steady s): read here only, passed into the pure classes."""
    return time.monotonic()


class WorldNode(Node):
    """Thin ROS wrapper around WorldSimulation and the world's decision classes."""

    def __init__(self) -> None:
        super().__init__("world_sim")
        p = declare(self, PARAMETERS, cross_check)
        self.world = world = WorldSetup.build(p)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.scenario, self.ids, self.lockstep, self.sim = world.scenario, world.ids, world.lockstep, world.sim
        self.stepping, self.start_up, self.gate, self.intake = world.stepping, world.start_up, world.gate, world.intake
        self.checkpoint = p["checkpoint"]
        if world.resumed:
            self.get_logger().info(f"resumed from checkpoint {self.checkpoint} at t={self.sim.time:.1f} s")
        self.plan: SwarmPlan | None = None

        self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, topics.CLOCK_QOS)
        self.states = StateOutput(self, self.ids, float(p["odometry_period"]))
        self.obstacle_pub = self.create_publisher(ObstacleSet, topics.OBSTACLES, topics.CONTROL_QOS)
        self.event_pub = self.create_publisher(SwarmEvent, topics.EVENTS, topics.EVENT_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, topics.MARKERS, topics.EVENT_QOS)
        self.static_marker_pub = self.create_publisher(MarkerArray, topics.MARKERS_STATIC, topics.PLAN_QOS)
        self.scenario_pub = self.create_publisher(String, topics.SCENARIO, topics.PLAN_QOS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, topics.DIAGNOSTICS_QOS)
        self.diagnostics_period, self.next_diagnostics = float(p["diagnostics_period"]), 0.0
        self.published = lifecycle.PublishCounts()
        self.published.publish(self.scenario_pub, String(data=Path(p["scenario"]).read_text()))
        self.run_pub = self.create_publisher(String, topics.RUN_RECORD, topics.PLAN_QOS)
        self.published.publish(self.run_pub, String(data=p["run_record"]))
        for index, uav_id in enumerate(self.ids):
            self.create_subscription(AccelStamped, topics.uav_command(uav_id), partial(self._on_command, index),
                                     topics.CONTROL_QOS)
        self.create_subscription(SwarmCommand, topics.SWARM_COMMANDS, self._on_swarm_command, topics.CONTROL_QOS)
        self.create_subscription(SwarmPlan, topics.PLAN, self._on_plan, topics.PLAN_QOS)
        self.create_subscription(PlannerSync, topics.PLANNER_SYNC, self._on_planner_sync, topics.CONTROL_QOS)

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(float(p["tick_period"]), self._tick, clock=steady)
        self.create_timer(float(p["marker_period"]), self._publish_markers, clock=steady)
        self.wake = self.create_timer(1.0, self._on_wake, clock=steady, autostart=False)  # a capped step, when due
        if self.checkpoint:
            self.create_timer(float(p["checkpoint_period"]), lambda: self.sim.save_checkpoint(self.checkpoint),
                              clock=steady)
        self.published.publish(self.static_marker_pub,
                               markers.static_world(self.scenario, self.get_clock().now().to_msg()))
        self.get_logger().info(world.description(p["dynamics_model"]))

    def _on_parameters_set(self, parameters: list[Parameter]) -> None:
        """Accepted sets (the table's check and cross_check passed): to the parts that use the values."""
        self.world.apply({parameter.name: parameter.value for parameter in parameters})

    def _on_command(self, index: int, msg: AccelStamped) -> None:
        accel, stamp = msg.accel.linear, nanoseconds_of(msg.header.stamp)
        command = self.intake.take(index, stamp, (accel.x, accel.y, accel.z), self.gate.current_ns, _now())
        self._apply(stamp, [] if command is None else [(index, command)])

    def _on_swarm_command(self, msg: SwarmCommand) -> None:
        """Several agents' commands of one stamp (an agent process's batch): each as on /uavN/cmd_accel."""
        stamp = nanoseconds_of(msg.header.stamp)
        self._apply(stamp, self.intake.batch(stamp, msg.uav_ids, [(a.x, a.y, a.z) for a in msg.accelerations],
                                             self.gate.current_ns, _now()))

    def _apply(self, stamp: int, taken: list | None) -> None:
        """The commands the intake took (None: a malformed batch): to the gate (held for the step) or the sim."""
        for warning in self.intake.pop_warnings():
            self.get_logger().warn(warning)
        if taken is None:
            return
        for index, command in taken:
            if self.lockstep:
                self.gate.command(index, stamp)
            else:
                self.sim.set_command(index, command)
        if self.lockstep:
            self._lockstep_step()

    def _on_plan(self, msg: SwarmPlan) -> None:
        feasible = all(cost.feasible for cost in msg.costs)
        refused = self.start_up.on_plan(feasible)
        for event in plan_events(msg, refused):
            self.event_pub.publish(event)
        if refused:
            self.get_logger().error(f"plan {msg.plan_id} refused: {sum(not c.feasible for c in msg.costs)} infeasible "
                                    "UAVs (allow_infeasible is false); the clock stays at 0")
            return
        self.plan = msg
        self.stepping.add_plan(msg.plan_id, nanoseconds_of(msg.header.stamp))
        if self.lockstep:
            self.gate.plan(msg.plan_id)
            self._lockstep_step()

    def _on_planner_sync(self, msg: PlannerSync) -> None:
        pending = PendingPlan(int(msg.pending_plan_id), nanoseconds_of(msg.effective_time)) \
            if msg.replan_pending else None
        self.gate.planner_sync(nanoseconds_of(msg.header.stamp), pending)
        if self.lockstep:
            self._lockstep_step()

    def _poll_start(self) -> Poll:
        """Ask the start-up sequence (with the graph's answer if it needs one) and act on it."""
        names = self.start_up.awaited_now(self.sim.time)
        commanded = self.gate.all_commanded(0) if self.lockstep else self.intake.all_commanded
        poll = self.start_up.poll(self.sim.time, commanded, bool(names) and self.states.reach(self, names))
        if poll.republish:  # the awaited nodes may have missed every state before
            self._publish_start_up_states()
        if poll.begin:
            self.get_logger().info("simulation clock started")
            if self.lockstep:
                self.gate.begin(self.gate.current_ns, _now(), self.gate.observation_ns is not None)
        return poll

    def _lockstep_step(self) -> None:
        """Advance one control period if nothing blocks it (called on every input and tick)."""
        if not self.start_up.running and not self._poll_start().begin:
            return
        if self.stepping.finished(self.sim.time, self.sim.all_done):
            return
        next_time = self.sim.time + self.stepping.control_period
        active = (self.sim.modes != UavState.MODE_ARRIVED) & (self.sim.modes != UavState.MODE_COLLIDED)
        blockers = self.gate.blockers(nanoseconds_of(time_msg(next_time)), active, _now())
        for notice in self.gate.notices(self.ids, self.sim.time):
            self.get_logger().warn(notice)
        if blockers:
            return
        delay = self.stepping.pace(next_time, self.sim.time, _now())
        if delay > 0:  # under the speed cap: step when the wake timer fires (no sleep in a callback)
            self.wake.timer_period_ns = max(int(delay * 1e9), 1)
            self.wake.reset()
            return
        self.sim.set_commands(*self.intake.pop_received())
        self._publish_events(self.sim.advance(self.stepping.steps_per_control))
        stamp = time_msg(self.sim.time)
        observation = self._publish_instant(stamp)
        self.gate.begin(nanoseconds_of(stamp), _now(), observation)

    def _publish_events(self, events: list) -> None:
        """The step's safety events on /world/events; the breaches also as warnings on /rosout."""
        for event in events:
            msg = swarm_event(event, self.ids)
            self.published.publish(self.event_pub, msg)
            warning = event_warning(event.time, msg.kind, msg.uav_id, msg.other_id, msg.distance, msg.threshold)
            if warning:
                self.get_logger().warn(warning)

    def _on_wake(self) -> None:
        self.wake.cancel()
        self._lockstep_step()

    def _tick(self) -> None:
        if self.lockstep:  # until the start, a heartbeat of t = 0 when due; then timeouts of silent nodes
            if not self.start_up.running and self.start_up.heartbeat_due(_now()):
                self._publish_start_up_states()
            self._lockstep_step()
            return
        poll = self._poll_start()
        if poll.started and not self.stepping.finished(self.sim.time, self.sim.all_done):
            steps = self.stepping.free_steps()
            self._publish_events(self.sim.advance(steps) if steps else [])
        if poll.started or self.start_up.heartbeat_due(_now()):
            self._publish_instant(time_msg(self.sim.time))

    def _publish_instant(self, stamp: Time) -> bool:
        """One control instant's clock, states and (when due) obstacles; whether an observation went out."""
        self.clock_pub.publish(ClockMsg(clock=stamp))
        if self.diagnostics_period > 0 and self.sim.time >= self.next_diagnostics:
            self.diagnostics_pub.publish(world_diagnostics(self.sim, self.ids, stamp))
            self.next_diagnostics = (self.sim.time // self.diagnostics_period + 1) * self.diagnostics_period
        self.states.publish(stamp, self.sim.time, self.stepping.plan_in_force(nanoseconds_of(stamp)),
                            self.sim.positions, self.sim.velocities, self.sim.air_velocities, self.sim.modes)
        if not self.stepping.observation_due(self.sim.time):
            return False
        self.obstacle_pub.publish(obstacle_set(self.sim, stamp))
        return True

    def _publish_start_up_states(self) -> None:
        """The clock, states and obstacles of t = 0 (again) while the world waits to start."""
        stamp = time_msg(self.sim.time)
        self.stepping.observe_now(self.sim.time)
        observation = self._publish_instant(stamp)
        if self.lockstep:
            self.gate.begin(nanoseconds_of(stamp), _now(), observation)

    def _publish_markers(self) -> None:
        """The moving markers (UAVs, flown paths, plan, moving obstacles), only while someone subscribes."""
        if self.marker_pub.get_subscription_count():
            self.published.publish(self.marker_pub, markers.dynamic_world(
                self.scenario, self.sim.dynamic_obstacle_positions(), self.plan, self.states.flown.paths,
                time_msg(self.sim.time)))


def main(args: list[str] | None = None) -> None:
    with lifecycle.node_process() as stopping:
        lifecycle.init(args)
        node = None
        try:
            if not stopping.is_set():
                node = WorldNode()
                lifecycle.spin([node], stopping)
        except (ScenarioError, ValueError) as error:
            if stopping.is_set():
                return
            print(error if isinstance(error, ParameterError) else f"world_sim: {error}", file=sys.stderr)
            raise SystemExit(2) from None
        finally:
            if node is not None:
                print(node.published.line(), flush=True)
            lifecycle.exit_after_stop(stopping)  # a clean stop ends here: no DDS teardown (it can hang)
            lifecycle.bound_teardown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    main()

"""world_sim node: integrates the swarm, publishes /clock, states, odometry, obstacles, safety
events and RViz markers; takes acceleration commands from the agents (geometry_msgs/AccelStamped
on /uavN/cmd_accel, or a process's agents together as one swarm_msgs/SwarmCommand on
/swarm/commands; unknown ids and non-finite values dropped, counted, warned).

The states of a control instant go out as one swarm_msgs/SwarmState on /swarm/states (taken by the
run monitor, the planner and grouped agents) and, while someone subscribes to it, as the
swarm_msgs/UavState of each UAV on /uavN/state (single agents, recorders, foreign nodes, the
``ros2`` CLI); nav_msgs/Odometry likewise only while subscribed. Publishing is most of the
control loop's CPU (measured), and a message nobody takes costs it all the same.

The simulated clock stays at 0 until the plan is on /swarm/plan and every UAV's agent has sent
a command (``wait_for_agents``) and the states reach the nodes of ``start_after_subscribers``
(monitor, recorder; they then get t = 0 once more), so runs start the same way however long
start-up takes; until then the states of t = 0 are republished every ``heartbeat_period`` (a
heartbeat for late joiners; slower than the control rate, so that a 100-UAV start-up leaves the
CPU to the planner), and every ``planning_heartbeat_period`` while no plan is out (nobody commands).

Two stepping modes (``stepping``):

* ``lockstep`` (default): a fixed control period in simulated time (``control_period``, a whole
  multiple of the integration step ``step_size``). The states of control instant t_k go out, and
  the world advances to t_{k+1} only when world_sim.lockstep.LockstepGate lets it (a command
  stamped t_k from every flying agent that is not silent, the planner's answer to an obstacle
  observation of t_k, a pending replan's plan). ``real_time_factor`` caps the speed (0: as fast
  as the slowest node allows). The run's outcome does not depend on speed or machine load.
* ``free``: the update timer runs on the steady wall clock; each tick (``tick_period`` wall s)
  advances real_time_factor x tick_period of simulated time and publishes the states once, so
  the control period in simulated time is real_time_factor x tick_period and grows when the
  machine is loaded. Kept for interactive use with foreign nodes that do not answer every state.

Every state carries the plan in force (``plan_id``): in lockstep a plan takes effect at the first
control instant at or after its stamp (the planner stamps a replan with its effective time).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

import swarm_topics as topics
from swarm_msgs.msg import ObstacleSet, PlannerSync, SwarmCommand, SwarmEvent, SwarmPlan
from world_sim import markers
from world_sim.dynamics import FixedWingParams, make_model
from world_sim.lockstep import LockstepGate, PendingPlan, pace_delay, steps_per_period
from world_sim.messages import dynamic_obstacle_msgs, nanoseconds_of, static_obstacle_msgs, time_msg
from world_sim.scenario import ScenarioError, load_scenario
from world_sim.simulation import KIND_UAV, MODE_ARRIVED, MODE_COLLIDED, SafetyEvent, WorldSimulation
from world_sim.state_output import StateOutput
from world_sim.world_parameters import MODELS, STEPPING, declare_world_parameters


class WorldNode(Node):
    """Thin ROS wrapper around WorldSimulation."""

    def __init__(self) -> None:
        super().__init__("world_sim")
        declare_world_parameters(self)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        path = self.get_parameter("scenario").value
        self.scenario = load_scenario(path)
        model_name = self.get_parameter("dynamics_model").value
        if model_name not in MODELS:
            raise ValueError(f"parameter dynamics_model: must be one of {MODELS}, got {model_name!r}")
        initial_speed = self.get_parameter("initial_speed").value
        vehicle = None
        if model_name == "fixed_wing":
            vehicle = FixedWingParams(climb_min=float(self.get_parameter("climb_rate_min").value),
                                      climb_max=float(self.get_parameter("climb_rate_max").value),
                                      cruise_speed=self.scenario.cruise_speed)
        self.sim = WorldSimulation(
            self.scenario, make_model(model_name, vehicle),
            step_size=self._positive("step_size"),
            goal_tolerance=self._positive("goal_tolerance"),
            initial_speed=self.scenario.cruise_speed if initial_speed < 0 else initial_speed,
            command_timeout=self._positive("command_timeout"),
            disturbance_seed=self._disturbance_seed(),
        )
        self.checkpoint = self.get_parameter("checkpoint").value
        if self.checkpoint and Path(self.checkpoint).exists():
            self.sim.load_checkpoint(self.checkpoint)
            self.get_logger().info(f"resumed from checkpoint {self.checkpoint} at t={self.sim.time:.1f} s")
        self.ids = [int(uav_id) for uav_id in self.scenario.uav_ids]
        self.tick_period = self._positive("tick_period")
        self.heartbeat_period = self._positive("heartbeat_period")
        self.planning_heartbeat_period = self._positive("planning_heartbeat_period")
        self._next_heartbeat = 0.0
        self.stepping = self.get_parameter("stepping").value
        if self.stepping not in STEPPING:
            raise ValueError(f"parameter stepping: must be one of {STEPPING}, got {self.stepping!r}")
        self.lockstep = self.stepping == "lockstep"
        self.control_period = float(self.get_parameter("control_period").value)
        self.steps_per_control = steps_per_period(self.control_period, self.sim.step_size)
        self.real_time_factor = float(self.get_parameter("real_time_factor").value)
        if not (math.isfinite(self.real_time_factor) and (self.real_time_factor > 0 or
                                                          (self.lockstep and self.real_time_factor == 0))):
            raise ValueError(f"parameter real_time_factor: must be > 0 (or 0 = no cap in lockstep), "
                             f"got {self.real_time_factor}")
        self.wait_for_agents = bool(self.get_parameter("wait_for_agents").value)
        self.gate = LockstepGate(len(self.ids), agent_timeout=self._positive("agent_timeout"),
                                 planner_timeout=self._positive("planner_timeout"),
                                 plan_timeout=self._positive("plan_timeout"),
                                 wait_for_planner=bool(self.get_parameter("wait_for_planner").value))
        self._pace_anchor: tuple[float, float] | None = None  # (sim s, wall s) of the last speed change
        self.plans: list[tuple[int, int]] = []  # (plan_id, effective stamp ns) of every plan received
        self.future_commands = 0
        self.received_commands = np.zeros((len(self.ids), 3))  # lockstep: applied at the next step
        self.received = np.zeros(len(self.ids), dtype=bool)
        self.end_time = float(self.get_parameter("end_time").value)
        if not (math.isfinite(self.end_time) and self.end_time >= 0):
            raise ValueError(f"parameter end_time: must be a finite number >= 0, got {self.end_time}")
        self.awaited_subscribers = {name for name in self.get_parameter("start_after_subscribers").value if name}
        self._step_carry = 0.0
        self._running = False
        self.plan: SwarmPlan | None = None
        self.commanded: set[int] = set()
        self.flown: list[list[np.ndarray]] = [[] for _ in self.ids]
        self.flown_last = np.full((len(self.ids), 3), np.inf)  # the last point of each flown path

        self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, topics.CLOCK_QOS)
        self.states = StateOutput(self, self.ids, float(self.get_parameter("odometry_period").value))
        self.obstacle_pub = self.create_publisher(ObstacleSet, topics.OBSTACLES, topics.CONTROL_QOS)
        self.event_pub = self.create_publisher(SwarmEvent, topics.EVENTS, topics.EVENT_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, topics.MARKERS, topics.EVENT_QOS)
        self.static_marker_pub = self.create_publisher(MarkerArray, topics.MARKERS_STATIC, topics.PLAN_QOS)
        self.scenario_pub = self.create_publisher(String, topics.SCENARIO, topics.PLAN_QOS)
        self.published = topics.PublishCounts()
        self.published.publish(self.scenario_pub, String(data=Path(path).read_text()))
        for index, uav_id in enumerate(self.ids):
            self.create_subscription(AccelStamped, topics.uav_command(uav_id),
                                     lambda msg, index=index: self._on_command(index, msg),
                                     topics.CONTROL_QOS)
        self.index_of = {int(uav_id): index for index, uav_id in enumerate(self.ids)}
        self.unknown_commands = self.malformed_batches = 0
        self.create_subscription(SwarmCommand, topics.SWARM_COMMANDS, self._on_swarm_command, topics.CONTROL_QOS)
        self.create_subscription(SwarmPlan, topics.PLAN, self._on_plan, topics.PLAN_QOS)
        self.create_subscription(PlannerSync, topics.PLANNER_SYNC, self._on_planner_sync, topics.CONTROL_QOS)

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.tick_period, self._tick, clock=steady)
        self.create_timer(self._positive("marker_period"), self._publish_markers, clock=steady)
        if self.checkpoint:
            self.create_timer(self._positive("checkpoint_period"),
                              lambda: self.sim.save_checkpoint(self.checkpoint), clock=steady)
        self._next_obstacle_time = 0.0
        self.published.publish(self.static_marker_pub,
                               markers.static_world(self.scenario, self.get_clock().now().to_msg()))
        speed = ("as fast as the nodes allow" if self.real_time_factor == 0 else
                 f"real-time factor {'at most ' if self.lockstep else ''}{self.real_time_factor:g}")
        period = f"control period {self.control_period:g} s" if self.lockstep else f"tick {self.tick_period:g} s wall"
        self.get_logger().info(
            f"world_sim: scenario {self.scenario.name} ({self.scenario.n_uavs} UAVs), model {model_name}, "
            f"step {self.sim.step_size} s, {self.stepping} stepping, {period}, {speed}")

    def _positive(self, name: str) -> float:
        value = float(self.get_parameter(name).value)
        if not value > 0:
            raise ValueError(f"parameter {name}: must be > 0, got {value}")
        return value

    def _disturbance_seed(self) -> int | None:
        value = self.get_parameter("disturbance_seed").value
        if isinstance(value, bool) or not isinstance(value, int) or value < -1:
            raise ValueError(f"parameter disturbance_seed: must be an integer >= 0 or -1, got {value!r}")
        return None if value == -1 else value

    def _on_set_parameters(self, params: list) -> SetParametersResult:
        for param in params:
            number = isinstance(param.value, (int, float)) and not isinstance(param.value, bool) \
                and math.isfinite(param.value)
            uncapped = param.name == "real_time_factor" and self.lockstep and number and param.value == 0
            if param.name in ("real_time_factor", "marker_period", "agent_timeout", "planner_timeout",
                              "plan_timeout") and not (number and (param.value > 0 or uncapped)):
                return SetParametersResult(successful=False, reason=f"{param.name} must be a finite number > 0"
                                           + (" (or 0: no cap)" if param.name == "real_time_factor"
                                              and self.lockstep else ""))
        for param in params:
            if param.name == "real_time_factor":
                self.real_time_factor = float(param.value)
                self._pace_anchor = None
            elif param.name == "wait_for_agents":
                self.wait_for_agents = bool(param.value)
            elif param.name in ("agent_timeout", "planner_timeout", "plan_timeout"):
                setattr(self.gate, param.name, float(param.value))
        return SetParametersResult(successful=True)

    def _on_command(self, index: int, msg: AccelStamped) -> None:
        accel = msg.accel.linear
        self._take_command(index, nanoseconds_of(msg.header.stamp), (accel.x, accel.y, accel.z))
        if self.lockstep:
            self._lockstep_step()

    def _on_swarm_command(self, msg: SwarmCommand) -> None:
        """Several agents' commands of one stamp (an agent process's batch): each as on /uavN/cmd_accel."""
        stamp = nanoseconds_of(msg.header.stamp)
        if len(msg.uav_ids) != len(msg.accelerations):
            self.malformed_batches += 1
            self.get_logger().warn(f"dropped a swarm command with {len(msg.uav_ids)} ids and "
                                   f"{len(msg.accelerations)} accelerations ({self.malformed_batches} so far)",
                                   throttle_duration_sec=5.0)
            return
        for uav_id, accel in zip(msg.uav_ids, msg.accelerations, strict=True):
            index = self.index_of.get(int(uav_id))
            if index is None:
                self.unknown_commands += 1
                self.get_logger().warn(f"dropped a command for unknown UAV {uav_id} ({self.unknown_commands} so far)",
                                       throttle_duration_sec=5.0)
                continue
            self._take_command(index, stamp, (accel.x, accel.y, accel.z))
        if self.lockstep:
            self._lockstep_step()

    def _take_command(self, index: int, stamp: int, acceleration: tuple[float, float, float]) -> None:
        """One UAV's command answering the states of ``stamp`` (ns): checked, then held for the
        next lockstep step or applied at once (free mode)."""
        command = np.array(acceleration)
        if not np.all(np.isfinite(command)):
            self.get_logger().warn(f"dropped non-finite command for UAV {self.ids[index]}",
                                   throttle_duration_sec=5.0)
            return
        if self.lockstep and stamp > self.gate.current_ns:
            self.future_commands += 1
            self.get_logger().warn(f"dropped a command for UAV {self.ids[index]} stamped ahead of the world "
                                   f"({self.future_commands} so far)", throttle_duration_sec=5.0)
            return
        self.commanded.add(index)
        if self.lockstep:  # held until the step, so that start-up heartbeats show the initial state
            self.received_commands[index] = command
            self.received[index] = True
            self.gate.command(index, stamp)
        else:
            self.sim.set_command(index, command)

    def _on_plan(self, msg: SwarmPlan) -> None:
        if self.plan is None:
            self._next_heartbeat = 0.0  # the agents can answer now: heartbeat at once, then every heartbeat_period
        self.plan = msg
        self.plans.append((int(msg.plan_id), nanoseconds_of(msg.header.stamp)))
        if self.lockstep:
            self.gate.plan(msg.plan_id)
            self._lockstep_step()

    def _on_planner_sync(self, msg: PlannerSync) -> None:
        pending = PendingPlan(int(msg.pending_plan_id), nanoseconds_of(msg.effective_time)) \
            if msg.replan_pending else None
        self.gate.planner_sync(nanoseconds_of(msg.header.stamp), pending)
        if self.lockstep:
            self._lockstep_step()

    def plan_in_force(self, stamp_ns: int) -> int:
        """Id of the plan in force at ``stamp_ns`` (-1: none): lockstep, the newest one whose stamp
        (effective time) has come; free mode, the newest received."""
        ids = [plan_id for plan_id, effective in self.plans if effective <= stamp_ns or not self.lockstep]
        return max(ids, default=-1)

    @property
    def finished(self) -> bool:
        """Every UAV done, or the end time reached."""
        return self.sim.all_done or (self.end_time > 0 and self.sim.time >= self.end_time - 1e-9)

    def _subscribers_ready(self) -> bool:
        """Every awaited node (start_after_subscribers) takes the states (StateOutput.reach); the
        first time, the states of t = 0 go out once more, for them: they may have missed all before."""
        if not self.awaited_subscribers:
            return True
        if not self.states.reach(self, self.awaited_subscribers):
            return False
        self.awaited_subscribers = set()
        self._publish_start_up_states()
        return True

    @property
    def started(self) -> bool:
        """Running: not waiting, or plan and every agent's command seen (and the awaited subscribers
        there), or resumed mid-run."""
        if not self.wait_for_agents or self.sim.time > 0:
            return True
        if self.plan is None or not self._subscribers_ready():
            return False
        return self.gate.all_commanded(0) if self.lockstep else len(self.commanded) == len(self.ids)

    def _begin_running(self) -> None:
        self._running = True
        self.get_logger().info("simulation clock started")
        if self.lockstep:
            self.gate.begin(self.gate.current_ns, time.monotonic(), self.gate.observation_ns is not None)

    def _lockstep_step(self) -> None:
        """Advance one control period if nothing blocks it (called on every input and tick)."""
        if not self._running:
            if not self.started:
                return
            self._begin_running()
        if self.finished:
            return
        next_time = self.sim.time + self.control_period
        active = (self.sim.modes != MODE_ARRIVED) & (self.sim.modes != MODE_COLLIDED)
        blockers = self.gate.blockers(nanoseconds_of(time_msg(next_time)), active, time.monotonic())
        if self.gate.newly_silent:
            silent = [self.ids[i] for i in self.gate.newly_silent]
            self.get_logger().warn(f"t={self.sim.time:.1f} s: agents of UAVs {silent} silent for "
                                   f"{self.gate.agent_timeout:g} s: not waiting for them")
        if self.gate.gave_up_on_plan:
            self.gate.gave_up_on_plan = False
            self.get_logger().warn(f"t={self.sim.time:.1f} s: the announced replan did not come within "
                                   f"{self.gate.plan_timeout:g} s: flying on")
        if blockers:
            return
        wall = time.monotonic()
        if self._pace_anchor is None:
            self._pace_anchor = (self.sim.time, wall)
        delay = pace_delay(next_time, *self._pace_anchor, wall, self.real_time_factor)
        if delay > 0:
            time.sleep(delay)
        self.sim.set_commands(self.received, self.received_commands)
        self.received[:] = False
        for event in self.sim.advance(self.steps_per_control):
            self._publish_event(event)
        stamp = time_msg(self.sim.time)
        observation = self._publish_clock_states_obstacles(stamp)
        self.gate.begin(nanoseconds_of(stamp), time.monotonic(), observation)

    def _publish_clock_states_obstacles(self, stamp: Time) -> bool:
        """One control instant's publications; returns whether an obstacle observation went out."""
        self.clock_pub.publish(ClockMsg(clock=stamp))
        self._publish_states(stamp)
        if self.sim.time >= self._next_obstacle_time - 1e-9:
            self._next_obstacle_time = self.sim.time + self.scenario.obstacle_measurement_period
            self._publish_obstacles(stamp)
            return True
        return False

    def _tick(self) -> None:
        if self.lockstep:
            if self._running:
                self._lockstep_step()  # timeouts of silent agents / planner
            else:  # start-up heartbeat: the states of t = 0 until every node is ready
                if self._heartbeat_due():
                    self._publish_start_up_states()
                self._lockstep_step()
            return
        if self.started and not self._running:
            self._begin_running()
        if self.started and not self.finished:
            self._step_carry += self.real_time_factor * self.tick_period / self.sim.step_size
            steps = int(self._step_carry)
            self._step_carry -= steps
            if steps:
                for event in self.sim.advance(steps):
                    self._publish_event(event)
        if self.started or self._heartbeat_due():
            self._publish_clock_states_obstacles(time_msg(self.sim.time))

    def _publish_start_up_states(self) -> None:
        """The clock, states and obstacles of t = 0 (again) while the world waits to start."""
        stamp = time_msg(self.sim.time)
        self._next_obstacle_time = self.sim.time
        observation = self._publish_clock_states_obstacles(stamp)
        if self.lockstep:
            self.gate.begin(nanoseconds_of(stamp), time.monotonic(), observation)

    def _heartbeat_due(self) -> bool:
        """Whether a start-up heartbeat is due (every ``heartbeat_period`` wall s; before the first plan,
        when nobody can command yet, every ``planning_heartbeat_period``)."""
        now = time.monotonic()
        if now < self._next_heartbeat:
            return False
        self._next_heartbeat = now + (self.heartbeat_period if self.plan is not None else
                                      self.planning_heartbeat_period)
        return True

    def _publish_states(self, stamp: Time) -> None:
        positions = self.sim.positions
        self.states.publish(stamp, self.sim.time, self.plan_in_force(nanoseconds_of(stamp)), positions,
                            self.sim.velocities, self.sim.air_velocities, self.sim.modes)
        self._record_flown(positions)

    def _record_flown(self, positions: np.ndarray) -> None:
        """Append to each UAV's flown path (for the markers) once it moved FLOWN_PATH_SPACING from its last point."""
        moved = np.flatnonzero(np.linalg.norm(positions - self.flown_last, axis=1) > markers.FLOWN_PATH_SPACING)
        for index in moved:
            self.flown[index].append(positions[index].copy())
        self.flown_last[moved] = positions[moved]

    def _publish_obstacles(self, stamp: Time) -> None:
        msg = ObstacleSet(static_obstacles=static_obstacle_msgs(self.scenario.static_obstacles),
                          dynamic_obstacles=dynamic_obstacle_msgs(
                              self.scenario.dynamic_obstacles, self.sim.dynamic_obstacle_positions(),
                              self.sim.dynamic_obstacle_velocities(), self.sim.time))
        msg.header.stamp = stamp
        msg.header.frame_id = "world"
        self.obstacle_pub.publish(msg)

    def _publish_event(self, event: SafetyEvent) -> None:
        msg = SwarmEvent(kind=event.kind, uav_id=self.ids[event.uav_index],
                         other_id=self.ids[event.other] if event.kind == KIND_UAV else event.other,
                         distance=event.distance, threshold=event.threshold)
        msg.header.stamp = time_msg(event.time)
        msg.header.frame_id = "world"
        msg.position.x, msg.position.y, msg.position.z = map(float, event.position)
        self.published.publish(self.event_pub, msg)

    def _publish_markers(self) -> None:
        """The moving markers (UAVs, flown paths, plan, moving obstacles), only while someone subscribes."""
        if not self.marker_pub.get_subscription_count():
            return
        stamp = time_msg(self.sim.time)
        self.published.publish(self.marker_pub, markers.dynamic_world(
            self.scenario, self.sim.dynamic_obstacle_positions(), self.plan, self.flown, stamp))


def main(args: list[str] | None = None) -> None:
    with topics.node_process() as stopping:
        topics.init(args)
        node = None
        try:
            if not stopping.is_set():
                node = WorldNode()
                topics.spin([node], stopping)
        except (ScenarioError, ValueError) as error:
            if stopping.is_set():
                return
            print(f"world_sim: {error}", file=sys.stderr)
            raise SystemExit(2) from None
        finally:
            if node is not None:
                print(node.published.line(), flush=True)
            topics.exit_after_stop(stopping)  # a clean stop ends here: no DDS teardown (it can hang)
            topics.bound_teardown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    main()

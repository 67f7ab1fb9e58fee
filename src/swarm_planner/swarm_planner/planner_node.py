"""planner node: plans the swarm with the configured optimizer, publishes the plan, streams the
optimizer's progress and replans when the moving obstacle's observed motion threatens the plan
or when asked on /swarm/replan (std_srvs/Trigger).

A threat replans only the threatened UAVs; the others keep their paths, which the replanned ones
avoid like higher-priority UAVs. A replan departs from where the current plan puts each replanned
UAV at the departure time t0; the agents re-anchor on the new path from their actual position.
``stepping: lockstep`` (default) depends on no wall time: threat checks run on the obstacle
observations, each is answered on /swarm/planner_sync (announcing a replan and its t0), the planning
latency is simulated. ``stepping: free``: checks on the state stream, t0 from the measured sim/wall
rate. Every decision (when to check, when and from what to plan, t0, what the answer announces, the
start-up wait and the mid-run takeover) is :class:`~swarm_planner.replan_policy.ReplanPolicy`'s.

This module translates messages, parameters and the wall clock (read here only, ``WALL``) into that
policy's inputs and its answers into messages. Threads: the executor thread owns all node state (the
policy, the parameter values, the publishers). Planning runs in a child process driven by the
:class:`~swarm_planner.plan_worker.PlanWorker` thread, which owns that process and nothing else: it
gets immutable jobs and hands back progress and results through a queue and this node's guard
condition, applied here in the executor.
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from nav_msgs.msg import Path
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from std_srvs.srv import Trigger

import swarm_topics as topics
from swarm_msgs.msg import ObstacleSet, PlannerProgress, PlannerSync, SwarmState
from swarm_msgs.msg import SwarmPlan as SwarmPlanMsg
from swarm_node import lifecycle
from swarm_node.parameters import ParameterError
from swarm_node.ros_parameters import declare
from swarm_planner.mission.diagnosis import describe_infeasible
from swarm_planner.plan_jobs import PlanProgress, PlanResult
from swarm_planner.plan_messages import plan_to_msg
from swarm_planner.plan_worker import PlanWorker
from swarm_planner.planner_parameters import PARAMETERS, options_error
from swarm_planner.replan_policy import ReplanPolicy, Sync
from swarm_topics.swarm_states import unpack_swarm_state
from world_sim.messages import seconds_of, time_msg
from world_sim.obstacles import DynamicObstacles
from world_sim.scenario import ScenarioError, load_scenario

WALL = time.monotonic  # the node's one wall clock, passed into the policy and the worker
STARTUP_POLL = 0.1  # wall s between start-up checks while a first plan waits for the UAV states


class PlannerNode(Node):
    """Thin ROS wrapper around the replan policy and the planning worker (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("planner")
        self.values = declare(self, PARAMETERS, cross_check=options_error)  # kept current by _on_parameters_set
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.lockstep = self.values["stepping"] == "lockstep"
        self.scenario = load_scenario(self.values["scenario"])
        self.policy = ReplanPolicy(self.scenario, self.values, log=self._log)

        self.published = lifecycle.PublishCounts()
        self.plan_pub = self.create_publisher(SwarmPlanMsg, topics.PLAN, topics.PLAN_QOS)
        # no QoS-event handlers on the N path publishers (a subscriber with incompatible QoS still warns on its
        # side): each handler is in the wait set SingleThreadedExecutor rebuilds per wake-up, and with 100 UAVs
        # that rebuild was most of the planner's CPU (py-spy), woken by /clock at every control instant
        quiet = PublisherEventCallbacks(use_default_callbacks=False)
        self.path_pubs = {i: self.create_publisher(Path, topics.uav_path(i), topics.PLAN_QOS, event_callbacks=quiet)
                          for i in self.policy.ids}
        self.progress_pub = self.create_publisher(PlannerProgress, topics.PLANNER_PROGRESS, topics.PROGRESS_QOS)
        self.sync_pub = self.create_publisher(PlannerSync, topics.PLANNER_SYNC, topics.CONTROL_QOS)
        # best effort: the states only guard free-mode replans and detect a mid-run restart (dropped in
        # lockstep once the first plan is out: they would cost a callback per control instant)
        self.state_subscriptions = [
            self.create_subscription(SwarmState, topics.SWARM_STATES, self._on_swarm_state, topics.TELEMETRY_QOS)]
        self.create_subscription(ObstacleSet, topics.OBSTACLES, self._on_obstacles, topics.CONTROL_QOS)
        self.create_service(Trigger, topics.REPLAN_SERVICE, self._on_replan_request)
        self.startup_timer = self.create_timer(STARTUP_POLL, self._dispatch,
                                               clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.worker_output = self.create_guard_condition(self._on_worker_output)
        self.worker = PlanWorker(self.worker_output.trigger, WALL)
        self._dispatch()

    # inputs
    def _on_parameters_set(self, params: list[RosParameter]) -> None:
        self.values.update({param.name: param.value for param in params if param.name in self.values})

    def _on_swarm_state(self, msg: SwarmState) -> None:
        try:
            states = unpack_swarm_state(msg)
        except ValueError as error:
            self.get_logger().warn(f"dropped a swarm state ({error})", throttle_duration_sec=5.0)
            return
        if self.policy.state(seconds_of(msg.header.stamp), WALL(), states.uav_ids, states.positions,
                             states.velocities, states.modes):
            self.get_logger().warn("dropped malformed states (non-finite or unknown UAV)", throttle_duration_sec=5.0)
        self._dispatch()

    def _on_obstacles(self, msg: ObstacleSet) -> None:
        obstacles = msg.dynamic_obstacles
        radii = np.array([o.radius for o in obstacles])
        positions = np.array([[o.position.x, o.position.y] for o in obstacles]).reshape(-1, 2)
        velocities = np.array([[o.velocity.x, o.velocity.y] for o in obstacles]).reshape(-1, 2)
        observed = None
        if not (np.all(np.isfinite(positions)) and np.all(np.isfinite(velocities)) and np.all(radii > 0)):
            self.get_logger().warn("dropped a malformed obstacle message", throttle_duration_sec=5.0)
        elif obstacles:
            observed = DynamicObstacles.from_observation(positions, velocities, radii, seconds_of(msg.header.stamp))
        sync = self.policy.observation(seconds_of(msg.header.stamp), observed)
        if sync is not None:
            self._publish_sync(sync, msg.header.stamp)  # answered with the observation's own stamp
        self._dispatch()
        if not self.policy.states_needed and self.state_subscriptions:
            for subscription in self.state_subscriptions:
                self.destroy_subscription(subscription)
            self.state_subscriptions = []

    def _on_replan_request(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.policy.replan_request()
        self._dispatch()
        return response

    # planning
    def _dispatch(self) -> None:
        """Start the job the policy decides on (if any); poll the start-up wait on the wall timer."""
        dispatch = self.policy.next_job(WALL())
        if dispatch.sync is not None:
            self._publish_sync(dispatch.sync, time_msg(dispatch.sync.stamp))
        if dispatch.job is not None:
            self.worker.submit(dispatch.job)
        waiting = self.policy.waiting_for_states
        if waiting and self.startup_timer.is_canceled():
            self.startup_timer.reset()
        elif not waiting and not self.startup_timer.is_canceled():
            self.startup_timer.cancel()

    def _on_worker_output(self) -> None:
        for output in self.worker.outputs():
            if isinstance(output, PlanProgress):
                msg = PlannerProgress(**asdict(output))
                msg.header.stamp = self.get_clock().now().to_msg()
                self.published.publish(self.progress_pub, msg)
            else:
                self._apply(output)
        self._dispatch()

    def _apply(self, result: PlanResult) -> None:
        """Publish the plan in force after ``result`` (paths, then the plan) and any withdrawn announcement."""
        applied, job = self.policy.finish(result), result.job
        if applied.plan is not None:
            stamp = time_msg(job.start_time) if self.lockstep else self.get_clock().now().to_msg()
            msg = plan_to_msg(applied.plan, applied.plan_id, stamp, job.reason, job.replanned)
            for uav_id, path in zip(msg.uav_ids, msg.paths, strict=True):
                self.published.publish(self.path_pubs[uav_id], path)
            self.published.publish(self.plan_pub, msg)
            feasible = sum(cost.feasible for cost in msg.costs)
            self.get_logger().info(
                f"plan {applied.plan_id} ({job.reason}, {job.algorithm}, UAVs {list(job.replanned)}): fitness "
                f"{msg.total_fitness:.3f}, {feasible}/{len(msg.costs)} feasible, {result.wall:.2f} s wall, "
                f"departing t={job.start_time:.1f} s")
            for line in describe_infeasible([(uav.uav_id, uav.cost) for uav in applied.plan.uavs]):
                self.get_logger().warning(f"plan {applied.plan_id}: {line}")
        if applied.sync is not None:
            self._publish_sync(applied.sync, time_msg(applied.sync.stamp))

    # outputs
    def _publish_sync(self, sync: Sync, stamp: Time) -> None:
        msg = PlannerSync(plan_id=sync.plan_id, replan_pending=sync.pending is not None)
        if sync.pending is not None:
            msg.pending_plan_id, departure = sync.pending
            msg.effective_time = time_msg(departure)
        msg.header.stamp = stamp
        self.sync_pub.publish(msg)

    def _log(self, level: str, message: str) -> None:
        """The policy's messages (rclpy ties a severity to each call site: one call per level)."""
        logger = self.get_logger()
        if level == "error":
            logger.error(message)
        elif level == "warn":
            logger.warn(message)
        else:
            logger.info(message)

    def stop(self) -> None:
        self.worker.stop()


def main(args: list[str] | None = None) -> None:
    with lifecycle.node_process() as stopping:
        lifecycle.init(args)
        node = None
        try:
            if not stopping.is_set():
                node = PlannerNode()
                lifecycle.spin([node], stopping, SingleThreadedExecutor())  # planning has its own worker thread
        except (ScenarioError, ValueError) as error:
            if stopping.is_set():
                return
            print(error if isinstance(error, ParameterError) else f"planner: {error}", file=sys.stderr)
            raise SystemExit(2) from None
        finally:
            lifecycle.bound_teardown()
            if node is not None:
                node.stop()
                print(node.published.line(), flush=True)
                node.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    main()

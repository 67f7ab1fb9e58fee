"""The launcher's monitor node: follows the UAV states of a run (/swarm/states) until it is over.

A run is over when every UAV has arrived or collided, when the simulated time passes the
timeout, when a process died, or when the launcher got SIGINT/SIGTERM. The collected states are
turned into the run's metrics by swarm_bringup.run_metrics. The monitor subscribes reliably
(every state and formation status of the run, so that the metrics of a lockstep run are the same
every time) and takes every ready message between its checks of the run (every 0.1 s of wall time).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

import swarm_topics as topics
from swarm_bringup.run_metrics import TraceBuilder, run_metrics
from swarm_msgs.msg import FormationStatus, FormationStatusArray, SwarmPlan, SwarmState
from swarm_topics.swarm_states import unpack_swarm_state
from world_sim.messages import seconds_of
from world_sim.scenario import Scenario
from world_sim.simulation import MODE_ARRIVED, MODE_COLLIDED

STARTUP_TIMEOUT = 120.0  # wall s for the first plan and first simulated second
DRAIN_TIME = 0.5  # wall s to take the last states and statuses after the run is over


@dataclass
class RunOutcome:
    summary: dict
    reason: str
    crashed: list = field(default_factory=list)


class RunMonitor(Node):
    """Collects states, formation status and plan ids of every UAV."""

    def __init__(self, scenario: Scenario, batched_status: bool = False) -> None:
        """``batched_status``: the agents send their statuses batched per process (/swarm/formation_status)."""
        super().__init__("swarm_monitor")
        self.trace = TraceBuilder([int(i) for i in scenario.uav_ids])
        self.sim_time = 0.0
        self.create_subscription(SwarmState, topics.SWARM_STATES, self._on_states, topics.CONTROL_QOS)
        if batched_status:
            self.create_subscription(FormationStatusArray, topics.SWARM_FORMATION_STATUS,
                                     lambda msg: [self._on_formation(status) for status in msg.statuses],
                                     topics.STATUS_QOS)
        for uav_id in scenario.uav_ids if not batched_status else ():
            self.create_subscription(FormationStatus, topics.uav_formation_status(int(uav_id)), self._on_formation,
                                     topics.STATUS_QOS)
        self.create_subscription(SwarmPlan, topics.PLAN, self._on_plan, topics.PLAN_QOS)

    def _on_states(self, msg: SwarmState) -> None:
        try:
            states = unpack_swarm_state(msg)
        except ValueError as error:
            self.get_logger().warn(f"dropped a swarm state ({error})", throttle_duration_sec=5.0)
            return
        stamp = seconds_of(msg.header.stamp)
        self.sim_time = max(self.sim_time, stamp)
        self.trace.add_states(stamp, states.uav_ids, states.positions, states.modes)

    def _on_formation(self, msg: FormationStatus) -> None:
        if np.isfinite(msg.formation_error):
            deviation = msg.plan_deviation
            self.trace.add_formation(seconds_of(msg.header.stamp), msg.formation_error, msg.uav_id,
                                     (deviation.x, deviation.y, deviation.z))

    def _on_plan(self, msg: SwarmPlan) -> None:
        self.trace.add_plan(msg.plan_id)


def _drain(executor: EventsExecutor) -> None:
    """Take the run's last states and formation statuses (DRAIN_TIME of wall time)."""
    drained = time.monotonic() + DRAIN_TIME
    while time.monotonic() < drained:
        executor.spin_once(timeout_sec=0.05)


def monitor_run(scenario: Scenario, processes, *, timeout: float, real_time_factor: float,
                interrupted: dict, startup_timeout: float = STARTUP_TIMEOUT,
                graph: tuple[list[tuple[int, int]], int | None] | None = None,
                batched_status: bool = False) -> RunOutcome:
    """Spin the monitor until the run is over; return its metrics (with the relative formation
    metrics over ``graph`` = (edges, leader)) and why it stopped."""
    topics.yield_to_control_loop()  # (the nodes were started already: they keep their priority)
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)  # the launcher handles SIGINT/SIGTERM
    node = RunMonitor(scenario, batched_status)
    executor = EventsExecutor()  # it takes every state of the run: the executor with the least CPU per callback
    executor.add_node(node)
    began = time.monotonic()
    started_at: float | None = None
    reason = "timeout"
    crashed: list = []
    wall_limit = startup_timeout + 3.0 * timeout / (real_time_factor if real_time_factor > 0 else 1.0)
    next_check = 0.0
    try:
        while True:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() < next_check:
                continue
            next_check = time.monotonic() + 0.1
            if interrupted["signal"] is not None:
                reason = "interrupted"
                break
            crashed = processes.crashed()
            if crashed:
                reason = "process exited"
                break
            if started_at is None and node.sim_time > 0:
                started_at = time.monotonic()
            modes = node.trace.latest_modes()
            if modes is not None and np.all((modes == MODE_ARRIVED) | (modes == MODE_COLLIDED)):
                reason = "all UAVs arrived" if np.all(modes == MODE_ARRIVED) else "all UAVs done (collisions)"
                _drain(executor)
                break
            if node.sim_time >= timeout:  # (the world stops there: end_time)
                reason = "simulated-time timeout"
                _drain(executor)
                break
            if time.monotonic() - began > wall_limit or (started_at is None
                                                          and time.monotonic() - began > startup_timeout):
                reason = "wall-time timeout" if started_at else "start-up timeout (no plan or clock)"
                break
        wall = time.monotonic() - (started_at or began)
        summary = run_metrics(node.trace.build(wall_time=wall, until=timeout), scenario, graph=graph)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return RunOutcome(summary, reason, crashed)

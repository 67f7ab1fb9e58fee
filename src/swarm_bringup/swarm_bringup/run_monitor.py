"""The run monitor: follows the UAV states of a run (/swarm/states) until it is over, then writes summary.json.

A run is over when every UAV has arrived or collided, when the simulated time passes the
timeout, when a process died (the launcher's children), when the world refused the plan
(/world/events KIND_PLAN_REFUSED: infeasible UAVs and no ``allow_infeasible``; stop reason
REFUSED), or on SIGINT/SIGTERM. Each infeasible UAV of a plan (KIND_PLAN_INFEASIBLE) is printed as
it is announced, before the clock starts, and listed in summary.json's ``plan_infeasible``. While
it flies, the status of swarm_bringup.run_status is shown: one live line on a terminal
(``status_live``), else a plain line every ``status_period`` simulated seconds (0: none); and every
warning the moment it arrives — a limit breached (/world/events), a UAV that collided or holds, a
safety-filter fallback, a replan — with UAV ids and simulated time. The collected
states are turned into the run's metrics by swarm_bringup.run_metrics. The monitor subscribes
reliably (every state and formation status of the run, so that the metrics of a lockstep run are
the same every time) and takes every ready message between its checks of the run (every 0.1 s of
wall time).

``swarm run`` runs it inside the launcher's process (it also watches the children); under
``ros2 launch`` it is the ``run_monitor`` node (``ros2 run swarm_bringup run_monitor``) whose exit
ends the launch. Both take the parameters of swarm_bringup.bringup_parameters.MONITOR_PARAMETERS
from the run description and write the same summary.json.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from tqdm import tqdm

import swarm_topics as topics
from swarm_bringup.bringup_parameters import MONITOR_PARAMETERS
from swarm_bringup.run_metrics import TraceBuilder, formation_graph, run_metrics
from swarm_bringup.run_status import RunStatus
from swarm_bringup.run_summary import REFUSED, mission_succeeded, write_summary
from swarm_msgs.msg import FormationStatus, FormationStatusArray, SwarmEvent, SwarmPlan, SwarmState
from swarm_node import lifecycle
from swarm_node.parameters import ParameterError
from swarm_node.ros_parameters import declare
from swarm_planner.mission.diagnosis import Violation
from swarm_topics.swarm_states import unpack_swarm_state
from uav_agent.formation_config import ConfigError, load_config
from world_sim.health import event_warning
from world_sim.messages import seconds_of
from world_sim.scenario import ScenarioError, load_scenario
from world_sim.uav_modes import MODE_ARRIVED, MODE_COLLIDED

DRAIN_TIME = 0.5  # wall s to take the last states and statuses after the run is over


def infeasible_line(event: SwarmEvent) -> str:
    """One infeasible UAV of a plan event, e.g. ``UAV 12: terrain on leg 2: 140.0 m below the clearance``."""
    if event.constraint == "unknown":
        return f"UAV {event.uav_id}: infeasible (no diagnosis in the plan)"
    return f"UAV {event.uav_id}: " + Violation(event.constraint, int(event.leg), float(event.distance),
                                               int(event.other_id)).describe()


@dataclass
class RunOutcome:
    summary: dict
    reason: str
    crashed: list = field(default_factory=list)


class RunMonitor(Node):
    """Collects states, formation status and plan ids of every UAV."""

    def __init__(self, parameters: dict[str, Any] | None = None) -> None:
        """``parameters``: values of MONITOR_PARAMETERS given in-process (the launcher), else from --ros-args."""
        overrides = [RosParameter(name, value=value) for name, value in (parameters or {}).items()]
        super().__init__("swarm_monitor", parameter_overrides=overrides)
        self.settings = declare(self, MONITOR_PARAMETERS)
        self.scenario = load_scenario(self.settings["scenario"])
        formation = self.settings["formation_config"]
        self.graph = formation_graph(load_config(Path(formation))) if formation else None
        self.trace = TraceBuilder([int(i) for i in self.scenario.uav_ids])
        self.sim_time = 0.0
        self.create_subscription(SwarmState, topics.SWARM_STATES, self._on_states, topics.CONTROL_QOS)
        if self.settings["batched_status"]:
            self.create_subscription(FormationStatusArray, topics.SWARM_FORMATION_STATUS,
                                     lambda msg: [self._on_formation(status) for status in msg.statuses],
                                     topics.STATUS_QOS)
        else:
            for uav_id in self.scenario.uav_ids:
                self.create_subscription(FormationStatus, topics.uav_formation_status(int(uav_id)),
                                         self._on_formation, topics.STATUS_QOS)
        self.create_subscription(SwarmPlan, topics.PLAN, self._on_plan, topics.PLAN_QOS)
        self.create_subscription(SwarmEvent, topics.EVENTS, self._on_event, topics.EVENT_QOS)
        self.infeasible: list[str] = []  # the plans' infeasible UAVs, as announced
        self.refused = False
        self.status = RunStatus(self.scenario)
        self.display = StatusDisplay(self.settings["status_live"], self.settings["status_period"])

    def _on_event(self, msg: SwarmEvent) -> None:
        warning = event_warning(seconds_of(msg.header.stamp), msg.kind, msg.uav_id, msg.other_id, msg.distance,
                                msg.threshold)
        if warning:
            self.display.warn(warning)
        if msg.kind == SwarmEvent.KIND_PLAN_INFEASIBLE:
            line = infeasible_line(msg)
            self.infeasible.append(line)
            print(f"swarm run: plan: {line}", flush=True)
        elif msg.kind == SwarmEvent.KIND_PLAN_REFUSED:
            self.refused = True
            print(f"swarm run: plan {msg.other_id} refused: {msg.uav_id} infeasible UAVs (nothing flies; "
                  "--allow-infeasible flies it with the safety filter)", flush=True)

    def _on_states(self, msg: SwarmState) -> None:
        try:
            states = unpack_swarm_state(msg)
        except ValueError as error:
            self.get_logger().warn(f"dropped a swarm state ({error})", throttle_duration_sec=5.0)
            return
        stamp = seconds_of(msg.header.stamp)
        self.sim_time = max(self.sim_time, stamp)
        self.trace.add_states(stamp, states.uav_ids, states.positions, states.modes)
        for warning in self.status.add_states(stamp, states.uav_ids, states.positions, states.modes):
            self.display.warn(warning)

    def _on_formation(self, msg: FormationStatus) -> None:
        if msg.safety_active:
            self.trace.add_safety(msg.uav_id, msg.safety_commands, msg.safety_changes, msg.safety_fallbacks,
                                  msg.safety_max_deviation, msg.safety_last_fallback)
            warning = self.status.add_safety(msg.uav_id, msg.safety_fallbacks, msg.safety_last_fallback)
            if warning:
                self.display.warn(warning)
        self.status.add_formation(msg.uav_id, msg.formation_error)
        if np.isfinite(msg.formation_error):
            deviation = msg.plan_deviation
            self.trace.add_formation(seconds_of(msg.header.stamp), msg.formation_error, msg.uav_id,
                                     (deviation.x, deviation.y, deviation.z))

    def _on_plan(self, msg: SwarmPlan) -> None:
        self.trace.add_plan(msg.plan_id)
        self.status.add_plan(list(msg.uav_ids), [np.array([[q.pose.position.x, q.pose.position.y,
                                                             q.pose.position.z] for q in path.poses])
                                                   for path in msg.paths])
        if msg.plan_id > 0:
            feasible, why = sum(cost.feasible for cost in msg.costs), msg.reason or "no reason given"
            self.display.warn(f"t={seconds_of(msg.header.stamp):.1f} s: replan {msg.plan_id} ({why}, {msg.algorithm}) "
                              f"of UAVs {list(msg.replanned_ids)}: {feasible}/{len(msg.costs)} feasible in the plan")


class StatusDisplay:
    """Where the status goes: a live terminal line (tqdm) or plain lines every ``period`` simulated s."""

    def __init__(self, live: bool, period: float) -> None:
        self.live, self.period = live, period
        self.bar: tqdm | None = None
        self.next_line = period

    def warn(self, line: str) -> None:
        if self.bar is not None:
            self.bar.write(f"swarm run: {line}", file=sys.stdout)
        else:
            print(f"swarm run: {line}", flush=True)

    def update(self, status: RunStatus) -> None:
        if status.first is None:
            return
        if self.live:
            if self.bar is None:
                self.bar = tqdm(total=0, bar_format="{desc}", file=sys.stdout, dynamic_ncols=True, mininterval=0.5)
            self.bar.set_description_str(status.line(), refresh=False)
            self.bar.update(0)
        elif self.period > 0 and status.time >= self.next_line:
            print(f"swarm run: {status.line()}", flush=True)
            self.next_line = (status.time // self.period + 1) * self.period

    def close(self) -> None:
        if self.bar is not None:
            self.bar.refresh()
            self.bar.close()


def _drain(executor: EventsExecutor) -> None:
    """Take the run's last states and formation statuses (DRAIN_TIME of wall time)."""
    drained = time.monotonic() + DRAIN_TIME
    while time.monotonic() < drained:
        executor.spin_once(timeout_sec=0.05)


def follow_run(node: RunMonitor, executor: EventsExecutor, stopped: threading.Event, processes=None) -> RunOutcome:
    """Spin the monitor until the run is over (``stopped``: a stop signal; ``processes``: the launcher's
    children, a crash ends the run); return the summary (metrics and the run's settings) and why it stopped."""
    settings = node.settings
    timeout, rtf, startup_timeout = settings["timeout"], settings["real_time_factor"], settings["startup_timeout"]
    began = time.monotonic()
    started_at: float | None = None
    reason = "timeout"
    crashed: list = []
    wall_limit = startup_timeout + 3.0 * timeout / (rtf if rtf > 0 else 1.0)
    next_check = 0.0
    while True:
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() < next_check:
            continue
        next_check = time.monotonic() + 0.1
        node.display.update(node.status)
        if stopped.is_set():
            reason = "interrupted"
            break
        crashed = processes.crashed() if processes is not None else []
        if crashed:
            reason = "process exited"
            break
        if node.refused:
            reason = REFUSED
            _drain(executor)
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
    node.display.close()
    wall = time.monotonic() - (started_at or began)
    summary = run_metrics(node.trace.build(wall_time=wall, until=timeout), node.scenario, graph=node.graph)
    summary.update(json.loads(settings["context"]))
    summary["stop_reason"] = reason
    summary["plan_infeasible"] = node.infeasible
    return RunOutcome(summary, reason, crashed)


class _Flag:
    """The launcher's interrupt dict seen as an event (set once a signal number is in it)."""

    def __init__(self, interrupted: dict) -> None:
        self.interrupted = interrupted

    def is_set(self) -> bool:
        return self.interrupted.get("signal") is not None


def monitor_run(parameters: dict[str, Any], processes, interrupted: dict) -> RunOutcome:
    """The launcher's in-process monitor: follow the run with ``parameters`` (the run description's
    monitor spec) until it is over; ``interrupted['signal']`` set by the launcher's signal handler."""
    lifecycle.yield_to_control_loop()  # (the nodes were started already: they keep their priority)
    lifecycle.init([])  # the launcher handles SIGINT/SIGTERM
    node = RunMonitor(parameters)
    executor = EventsExecutor()  # it takes every state of the run: the executor with the least CPU per callback
    executor.add_node(node)
    try:
        return follow_run(node, executor, _Flag(interrupted), processes)  # type: ignore[arg-type]
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def main(args: list[str] | None = None) -> None:
    """``ros2 run swarm_bringup run_monitor --ros-args -p scenario:=...``: follow one run and write its summary.

    Exit 0 once the summary is written, whatever the mission's outcome (summary.json and the log's
    table say it; under ``ros2 launch`` a failed mission is no crashed process); 2 on bad parameters.
    """
    with lifecycle.node_process() as stopping:
        lifecycle.init(args)
        lifecycle.yield_to_control_loop()
        try:
            node = RunMonitor()
        except (ParameterError, ScenarioError, ConfigError) as error:
            print(f"run_monitor: {error}", file=sys.stderr)
            rclpy.try_shutdown()
            raise SystemExit(2) from None
        executor = EventsExecutor()
        executor.add_node(node)
        try:
            outcome = follow_run(node, executor, stopping)
            write_summary(outcome.summary, Path(node.settings["summary"]))
            if not mission_succeeded(outcome.summary):
                node.get_logger().warn(f"the mission did not succeed ({outcome.reason}); summary written")
        finally:
            lifecycle.bound_teardown()
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    main()

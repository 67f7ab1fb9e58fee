"""Conversions between the world model's arrays and swarm_msgs/builtin messages."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from numpy.typing import NDArray
from std_msgs.msg import Header

from swarm_msgs.msg import CylinderObstacle, DynamicObstacle, ObstacleSet, SwarmEvent, SwarmPlan
from world_sim.health import Health, swarm_health
from world_sim.obstacles import DynamicObstacles, StaticObstacles
from world_sim.simulation import (
    KIND_DYNAMIC_OBSTACLE,
    KIND_OBSTACLE,
    KIND_TERRAIN,
    KIND_UAV,
    SafetyEvent,
    WorldSimulation,
)

BREACH_NAMES = {KIND_TERRAIN: "terrain", KIND_OBSTACLE: "obstacle", KIND_DYNAMIC_OBSTACLE: "moving obstacle",
                KIND_UAV: "separation"}


def time_msg(seconds: float) -> Time:
    """builtin_interfaces/Time of a simulated time in seconds (>= 0)."""
    nanoseconds = round(max(seconds, 0.0) * 1e9)
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def nanoseconds_of(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time (exact, for comparing stamps)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def seconds_of(stamp: Time) -> float:
    """Seconds of a builtin_interfaces/Time."""
    return stamp.sec + stamp.nanosec * 1e-9


def static_obstacle_msgs(obstacles: StaticObstacles) -> list[CylinderObstacle]:
    """One CylinderObstacle per static cylinder."""
    msgs = []
    for index, (centre, radius, height) in enumerate(zip(obstacles.centres, obstacles.radii, obstacles.heights,
                                                        strict=True)):
        msg = CylinderObstacle(id=index, radius=float(radius), height=float(height))
        msg.position.x, msg.position.y = float(centre[0]), float(centre[1])
        msgs.append(msg)
    return msgs


def dynamic_obstacle_msgs(obstacles: DynamicObstacles, positions: NDArray, velocities: NDArray,
                          time: float) -> list[DynamicObstacle]:
    """One DynamicObstacle per moving obstacle at the given positions; absent ones are skipped."""
    msgs = []
    for index in np.flatnonzero(time >= obstacles.start_times):
        msg = DynamicObstacle(id=int(index), radius=float(obstacles.radii[index]))
        msg.position.x, msg.position.y = map(float, positions[index])
        msg.velocity.x, msg.velocity.y = map(float, velocities[index])
        msgs.append(msg)
    return msgs


def obstacle_set(sim: WorldSimulation, stamp: Time) -> ObstacleSet:
    """The obstacle observation of the world now: every static cylinder and the present moving ones."""
    scenario = sim.scenario
    msg = ObstacleSet(static_obstacles=static_obstacle_msgs(scenario.static_obstacles),
                      dynamic_obstacles=dynamic_obstacle_msgs(scenario.dynamic_obstacles,
                                                              sim.dynamic_obstacle_positions(),
                                                              sim.dynamic_obstacle_velocities(), sim.time))
    msg.header.stamp = stamp
    msg.header.frame_id = "world"
    return msg


def swarm_event(event: SafetyEvent, ids: list[int]) -> SwarmEvent:
    """A safety event (or goal arrival) with the UAV indices turned into ids."""
    msg = SwarmEvent(kind=event.kind, uav_id=ids[event.uav_index],
                     other_id=ids[event.other] if event.kind == KIND_UAV else event.other,
                     distance=event.distance, threshold=event.threshold)
    msg.header.stamp = time_msg(event.time)
    msg.header.frame_id = "world"
    msg.position.x, msg.position.y, msg.position.z = map(float, event.position)
    return msg


def plan_events(msg: SwarmPlan, refused: bool) -> list[SwarmEvent]:
    """The plan's infeasible UAVs as /world/events (each its worst violation, KIND_PLAN_INFEASIBLE), and
    KIND_PLAN_REFUSED (other_id: the plan id, uav_id: how many are infeasible) when it is refused."""
    events = []
    for cost in msg.costs:
        if cost.feasible:
            continue
        event = SwarmEvent(kind=SwarmEvent.KIND_PLAN_INFEASIBLE, uav_id=int(cost.uav_id), other_id=-1, leg=-1,
                           distance=float("nan"), threshold=float("nan"), constraint="unknown")
        if len(cost.violation_kinds):
            event.constraint, event.leg = str(cost.violation_kinds[0]), int(cost.violation_legs[0])
            event.distance, event.other_id = float(cost.violation_amounts[0]), int(cost.violation_others[0])
        events.append(event)
    if refused:
        events.append(SwarmEvent(kind=SwarmEvent.KIND_PLAN_REFUSED, uav_id=len(events), other_id=int(msg.plan_id),
                                 leg=-1, distance=float("nan"), threshold=float("nan")))
    for event in events:
        event.header.stamp = msg.header.stamp
        event.header.frame_id = "world"
    return events


def diagnostic_array(statuses: list[Health], stamp: Time) -> DiagnosticArray:
    """diagnostic_msgs/DiagnosticArray of the health statuses (world_sim.health)."""
    return DiagnosticArray(header=Header(stamp=stamp), status=[
        DiagnosticStatus(level=bytes([status.level]), name=status.name, hardware_id=status.hardware_id,
                         message=status.message, values=[KeyValue(key=k, value=v) for k, v in status.values])
        for status in statuses])


def world_diagnostics(sim: WorldSimulation, ids: list[int], stamp: Time) -> DiagnosticArray:
    """/diagnostics of the world's state now: every UAV and the world, breaches so far counted by kind."""
    breaches = {name: sum(event.kind == kind for event in sim.safety.events) for kind, name in BREACH_NAMES.items()}
    return diagnostic_array(swarm_health(sim.scenario, ids, sim.time, sim.positions, sim.modes, breaches), stamp)

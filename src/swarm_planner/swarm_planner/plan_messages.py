"""Conversion of a planned swarm (swarm_planner.mission.SwarmPlan) to swarm_msgs/SwarmPlan and
nav_msgs/Path, and back to waypoint arrays. Pose stamps carry the planned passing times."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from numpy.typing import NDArray

from swarm_msgs.msg import PathCost as PathCostMsg
from swarm_msgs.msg import SwarmPlan as SwarmPlanMsg
from swarm_planner.mission import SwarmPlan
from world_sim.messages import seconds_of, time_msg


def path_msg(waypoints: NDArray, times: NDArray, stamp: Time) -> Path:
    """nav_msgs/Path of waypoints (P, 3) m passed at times (P,) s; orientation along each leg."""
    msg = Path()
    msg.header.stamp = stamp
    msg.header.frame_id = "world"
    directions = np.diff(waypoints, axis=0)
    yaw = np.arctan2(directions[:, 1], directions[:, 0])
    yaw = np.append(yaw, yaw[-1]) if len(yaw) else np.zeros(len(waypoints))
    for point, passing_time, heading in zip(waypoints, times, yaw, strict=True):
        pose = PoseStamped()
        pose.header.stamp = time_msg(float(passing_time))
        pose.header.frame_id = "world"
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, point)
        pose.pose.orientation.z, pose.pose.orientation.w = float(np.sin(heading / 2)), float(np.cos(heading / 2))
        msg.poses.append(pose)
    return msg


def path_arrays(msg: Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Waypoints (P, 3) and passing times (P,) of a nav_msgs/Path."""
    points = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses]).reshape(-1, 3)
    times = np.array([seconds_of(p.header.stamp) for p in msg.poses])
    return points, times


def plan_to_msg(plan: SwarmPlan, plan_id: int, stamp: Time, reason: str = "",
                replanned: Sequence[int] = ()) -> SwarmPlanMsg:
    """swarm_msgs/SwarmPlan of a planned swarm (``reason`` and ``replanned``: why and which UAVs anew)."""
    msg = SwarmPlanMsg(plan_id=plan_id, reason=reason, replanned_ids=[int(i) for i in replanned],
                       algorithm=plan.method, seed=int(plan.seed),
                       cruise_speed=float(plan.cruise_speed), total_fitness=float(plan.total_fitness),
                       planning_time=float(plan.wall_time))
    msg.header.stamp = stamp
    msg.header.frame_id = "world"
    for uav in plan.uavs:
        cost = uav.cost
        msg.uav_ids.append(int(uav.uav_id))
        msg.paths.append(path_msg(uav.waypoints, uav.times, stamp))
        msg.costs.append(PathCostMsg(
            uav_id=int(uav.uav_id), length=float(cost.length), terrain=float(cost.f_tr),
            collision=float(cost.f_co), constraint_penalty=float(cost.constraint_penalty),
            constraint_violations=int(cost.constraint_violations),
            min_terrain_clearance=float(cost.min_terrain_clearance),
            min_obstacle_clearance=float(cost.min_obstacle_clearance),
            min_uav_separation=float(cost.min_uav_separation), feasible=bool(cost.feasible),
            violation_kinds=[v.kind for v in cost.violations], violation_legs=[int(v.leg) for v in cost.violations],
            violation_amounts=[float(v.amount) for v in cost.violations],
            violation_others=[int(v.other) for v in cost.violations]))
    return msg

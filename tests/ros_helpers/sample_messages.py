"""One instance of every swarm_msgs type with distinctive field values, shared by the publisher
process and the checking test."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Vector3
from nav_msgs.msg import Path

from swarm_msgs.msg import (
    CylinderObstacle,
    DynamicObstacle,
    FormationStatus,
    FormationStatusArray,
    ObstacleSet,
    PathCost,
    PlannerProgress,
    PlannerSync,
    SwarmCommand,
    SwarmEvent,
    SwarmPlan,
    SwarmState,
    UavState,
)


def _path(offset: float) -> Path:
    path = Path()
    path.header.frame_id = "world"
    for k in range(3):
        pose = PoseStamped()
        pose.header.stamp.sec = 10 * k
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = offset + k, 2.0 * k, 100.0 + k
        path.poses.append(pose)
    return path


def sample_messages() -> dict[str, object]:
    """Topic suffix -> message."""
    state = UavState(uav_id=7, heading=0.25, flight_path_angle=-0.05, airspeed=41.5, mode=UavState.MODE_HOLDING)
    state.header.stamp.sec, state.header.stamp.nanosec = 12, 500
    state.header.frame_id = "world"
    state.position.x, state.position.y, state.position.z = 1000.5, -20.25, 2500.0
    state.velocity.x, state.velocity.y, state.velocity.z = 40.0, 3.0, -1.5
    cost = PathCost(uav_id=3, length=30123.4, terrain=0.87, collision=10.0, constraint_penalty=20.0,
                    constraint_violations=2, min_terrain_clearance=55.5, min_obstacle_clearance=float("inf"),
                    min_uav_separation=812.0, feasible=False, violation_kinds=["climb", "separation"],
                    violation_legs=[0, -1], violation_amounts=[1.5, 120.25], violation_others=[-1, 4])
    plan = SwarmPlan(plan_id=4, algorithm="fovppso", seed=123456789012, cruise_speed=50.0, uav_ids=[0, 3],
                     paths=[_path(0.0), _path(5.0)], costs=[PathCost(uav_id=0, feasible=True), cost],
                     total_fitness=77.25, planning_time=3.5)
    progress = PlannerProgress(plan_id=4, uav_id=3, algorithm="vppso", iteration=17, max_iterations=100,
                               best_fitness=31.5, length=30.1, terrain=0.9, collision=0.0, constraint_penalty=0.0,
                               fractional_order=0.63)
    cylinder = CylinderObstacle(id=2, radius=2000.0, height=2500.0)
    cylinder.position.x, cylinder.position.y = 20000.0, 20000.0
    moving = DynamicObstacle(id=0, radius=1000.0)
    moving.position.x, moving.position.y = 10000.0, 10500.0
    moving.velocity.x, moving.velocity.y = 50.0, 50.0
    obstacles = ObstacleSet(static_obstacles=[cylinder], dynamic_obstacles=[moving])
    status = FormationStatus(uav_id=5, formation_error=12.5, velocity_disagreement=0.75, consensus_delay=0.2,
                             neighbours_heard=[3, 7], mode=1, dropped_invalid=1, dropped_unknown_id=2,
                             dropped_stale=3, dropped_injected_loss=4, plans_rejected=5)
    event = SwarmEvent(kind=SwarmEvent.KIND_UAV, uav_id=1, other_id=2, distance=450.0, threshold=500.0)
    event.position.x = 123.0
    swarm_state = SwarmState(plan_id=4, uav_ids=[7, 8], positions=[1000.5, -20.25, 2500.0, 1.0, 2.0, 3.0],
                             velocities=[40.0, 3.0, -1.5, 0.0, 0.0, 0.0], headings=[0.25, 0.0],
                             flight_path_angles=[-0.05, 0.0], airspeeds=[41.5, 0.0],
                             modes=[UavState.MODE_HOLDING, UavState.MODE_ARRIVED])
    swarm_state.header = state.header
    command = SwarmCommand(uav_ids=[7, 8], accelerations=[Vector3(x=0.5, y=-1.25, z=2.0), Vector3(z=-9.5)])
    command.header = state.header
    sync = PlannerSync(replan_pending=True, pending_plan_id=5, effective_time=Time(sec=30, nanosec=250))
    statuses = FormationStatusArray(statuses=[status, FormationStatus(uav_id=6, mode=3)])
    statuses.header = state.header
    return {"state": state, "plan": plan, "progress": progress, "obstacles": obstacles, "status": status,
            "statuses": statuses, "event": event, "cost": cost, "swarm_state": swarm_state,
            "swarm_command": command, "sync": sync}

"""The world's state publications of one control instant: /swarm/states always, /uavN/state and
/uavN/odom only while someone subscribes (see world_node's module docstring for why).

The airspeed, heading and flight-path angle of a state are those of the air-relative velocity;
odometry goes out every ``odometry_period`` simulated seconds (0: with every state). Each UAV's
flown path (for the markers) is recorded from the published positions.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSCompatibility, qos_check_compatible

import swarm_topics as topics
from swarm_msgs.msg import SwarmState, UavState
from swarm_topics.swarm_states import pack_swarm_state
from world_sim import markers
from world_sim.start_up import Endpoints, subscribers_reached


class StateOutput:
    """The state publishers of the UAVs ``ids`` on ``node``."""

    def __init__(self, node: Node, ids: list[int], odometry_period: float) -> None:
        self.ids = ids
        self._id_array = np.asarray(ids)
        self.odometry_period = odometry_period
        self._next_odometry_time = 0.0
        self.swarm_pub = node.create_publisher(SwarmState, topics.SWARM_STATES, topics.CONTROL_QOS)
        self.state_pubs = [node.create_publisher(UavState, topics.uav_state(i), topics.CONTROL_QOS) for i in ids]
        self.odom_pubs = [node.create_publisher(Odometry, topics.uav_odom(i), topics.TELEMETRY_QOS) for i in ids]
        self.flown = FlownPaths(len(ids))

    def reach(self, node: Node, names: set[str]) -> bool:
        """Whether states published now reach the nodes ``names`` (start_up.subscribers_reached of
        the graph's subscriptions of /swarm/states and, only if needed, of each /uavN/state)."""
        return subscribers_reached(names, _endpoints(node, topics.SWARM_STATES, self.swarm_pub),
                                   (_endpoints(node, topics.uav_state(uav_id), publisher)
                                    for uav_id, publisher in zip(self.ids, self.state_pubs, strict=True)))

    def publish(self, stamp: Time, time: float, plan_id: int, positions: np.ndarray, velocities: np.ndarray,
                air_velocities: np.ndarray, modes: np.ndarray) -> None:
        """The states of simulated time ``time`` (s), stamped ``stamp``, with the plan in force."""
        air = air_velocities
        speed = np.linalg.norm(air, axis=1)
        heading = np.arctan2(air[:, 1], air[:, 0])
        path_angle = np.arctan2(air[:, 2], np.hypot(air[:, 0], air[:, 1]))
        odometry = time >= self._next_odometry_time - 1e-9
        if odometry:
            self._next_odometry_time = time + self.odometry_period
        swarm = SwarmState()
        swarm.header.stamp = stamp
        swarm.header.frame_id = "world"
        pack_swarm_state(swarm, plan_id, self._id_array, positions, velocities, heading, path_angle, speed, modes)
        for index, uav_id in enumerate(self.ids):
            wanted_state = self.state_pubs[index].get_subscription_count() > 0
            wanted_odometry = odometry and self.odom_pubs[index].get_subscription_count() > 0
            if wanted_state or wanted_odometry:
                state = UavState(uav_id=uav_id, heading=float(heading[index]),
                                 flight_path_angle=float(path_angle[index]), airspeed=float(speed[index]),
                                 mode=int(modes[index]), plan_id=plan_id)
                state.header = swarm.header
                state.position.x, state.position.y, state.position.z = map(float, positions[index])
                state.velocity.x, state.velocity.y, state.velocity.z = map(float, velocities[index])
                if wanted_state:
                    self.state_pubs[index].publish(state)
                if wanted_odometry:
                    self.odom_pubs[index].publish(markers.odometry(state, f"uav{uav_id}/base_link"))
        self.swarm_pub.publish(swarm)
        self.flown.record(positions)


def _endpoints(node: Node, topic: str, publisher: Publisher) -> Endpoints:
    """The subscriptions of ``topic``: their nodes, how many can take CONTROL_QOS, how many ``publisher`` matched."""
    subscriptions = node.get_subscriptions_info_by_topic(topic)
    compatible = sum(qos_check_compatible(topics.CONTROL_QOS, info.qos_profile)[0] != QoSCompatibility.ERROR
                     for info in subscriptions)
    return Endpoints(frozenset(info.node_name for info in subscriptions), compatible,
                     publisher.get_subscription_count())


class FlownPaths:
    """Each UAV's flown path as points ``markers.FLOWN_PATH_SPACING`` apart (pure)."""

    def __init__(self, n_uavs: int) -> None:
        self.paths: list[list[np.ndarray]] = [[] for _ in range(n_uavs)]
        self.last = np.full((n_uavs, 3), np.inf)  # the last point of each path

    def record(self, positions: np.ndarray) -> None:
        """Append each position that lies more than the spacing from its path's last point."""
        moved = np.flatnonzero(np.linalg.norm(positions - self.last, axis=1) > markers.FLOWN_PATH_SPACING)
        for index in moved:
            self.paths[index].append(positions[index].copy())
        self.last[moved] = positions[moved]

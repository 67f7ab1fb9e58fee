"""recorder node: records every swarm topic into a rosbag2 folder (metadata.yaml + MCAP) from
serialized messages, readable by ``ros2 bag info/play`` and by the rosbags library.

Topics are discovered continuously (names under /clock, /swarm, /world and /uavN, but not
/swarm/states and /swarm/formation_status: the same states and statuses as the /uavN/state and
/uavN/formation_status topics, which world and agents publish while the recorder subscribes to
them); each is
subscribed with the QoS its publishers offer (reliable and transient-local where they all are,
as ``ros2 bag record`` does), raw, so nothing is deserialized. The QoS those publishers offer is
stored with each topic (``offered_qos_profiles``, as rosbag2 does), so that a player can offer it
again. The bag is closed on shutdown (SIGINT/SIGTERM included), which writes metadata.yaml.
Message definitions of swarm_msgs are read from the installed .msg files so that the bag is
self-describing.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Iterable
from pathlib import Path

import rclpy
from ament_index_python.packages import get_package_share_directory
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from swarm_bringup.bringup_parameters import RECORDER_PARAMETERS
from swarm_node import lifecycle
from swarm_node.ros_parameters import declare

# /swarm/states and /swarm/formation_status: the /uavN/state and /uavN/formation_status messages again
RECORDER_DEPTH = 1000  # history of each raw subscription of the recorder


def swarm_typestore():
    """Jazzy's standard types plus swarm_msgs, from the installed interface files."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    share = Path(get_package_share_directory("swarm_msgs")) / "msg"
    types = {}
    for path in sorted(share.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"swarm_msgs/msg/{path.stem}"))
    typestore.register(types)
    return typestore


def message_class(type_name: str) -> type:
    """Python class of a ROS type name like 'swarm_msgs/msg/UavState'."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def _policy(kind: type, value: int):
    """The rosbags enum member of an rmw policy value (rclpy and rosbags share rmw's numbering)."""
    try:
        return kind(int(value))
    except ValueError:
        return kind.UNKNOWN


def _qos_time(duration) -> QosTime:
    sec, nsec = divmod(int(duration.nanoseconds), 1_000_000_000)
    return QosTime(sec, nsec)


def offered_qos(profile: QoSProfile) -> Qos:
    """A publisher's offered QoS (from get_publishers_info_by_topic) as rosbags stores it in a bag."""
    return Qos(history=_policy(QosHistory, profile.history), depth=int(profile.depth),
               reliability=_policy(QosReliability, profile.reliability),
               durability=_policy(QosDurability, profile.durability), deadline=_qos_time(profile.deadline),
               lifespan=_qos_time(profile.lifespan), liveliness=_policy(QosLiveliness, profile.liveliness),
               liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def forwardable_topics(names_and_types: Iterable[tuple[str, list[str]]], pattern: re.Pattern,
                       known: Iterable[str] = ()) -> list[tuple[str, str]]:
    """(topic, type) of the graph's topics that match ``pattern``, have one type and are not known yet."""
    known = set(known)
    return [(topic, types[0]) for topic, types in names_and_types
            if topic not in known and pattern.match(topic) and len(types) == 1]


def matching_qos(publishers: list, depth: int) -> QoSProfile:
    """Subscription QoS for these publishers (``get_publishers_info_by_topic``): reliable / transient-local
    only when every publisher is (what ``ros2 bag record`` does), else best effort / volatile."""
    reliable = bool(publishers) and all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
    latched = bool(publishers) and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                       for p in publishers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class RecorderNode(Node):
    """Raw subscriptions to every matching topic, written straight into a rosbag2 writer."""

    def __init__(self) -> None:
        super().__init__("recorder")
        self.settings = declare(self, RECORDER_PARAMETERS)
        output = Path(self.settings["output"])
        if not str(output) or output.exists():
            raise ValueError(f"parameter output: {output!s} must be a path that does not exist yet")
        output.parent.mkdir(parents=True, exist_ok=True)
        self.pattern = re.compile(self.settings["topic_pattern"])
        self.typestore = swarm_typestore()
        self.writer = Writer(output, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        # discovery is a wall-time matter: the simulated clock is held at 0 until the recorder is subscribed
        self.create_timer(float(self.settings["discovery_period"]), self._discover,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"recording to {output}")

    def _discover(self) -> None:
        try:
            self._subscribe_new_topics()
        except RCLError:
            if rclpy.ok(context=self.context):
                raise  # a real failure; during shutdown the graph is simply gone

    def _subscribe_new_topics(self) -> None:
        known = len(self.connections)
        self._subscribe_matching_topics()
        if len(self.connections) > known:
            self.get_logger().info(f"recording {len(self.connections)} topics")

    def _subscribe_matching_topics(self) -> None:
        for topic, type_name in forwardable_topics(self.get_topic_names_and_types(), self.pattern, self.connections):
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            try:
                msg_type = message_class(type_name)
                connection = self.writer.add_connection(
                    topic, type_name, typestore=self.typestore,
                    offered_qos_profiles=[offered_qos(info.qos_profile) for info in infos])
            except (ImportError, AttributeError, KeyError) as error:
                self.get_logger().warn(f"cannot record {topic} ({type_name}): {error}", throttle_duration_sec=10.0)
                continue
            self.connections[topic] = connection
            self.counts[topic] = 0
            self.create_subscription(msg_type, topic, lambda data, topic=topic: self._write(topic, data),
                                     matching_qos(infos, RECORDER_DEPTH), raw=True)

    def _write(self, topic: str, data: bytes) -> None:
        self.writer.write(self.connections[topic], self.get_clock().now().nanoseconds, data)
        self.counts[topic] += 1

    def close(self) -> None:
        """Close the bag (writes metadata.yaml) and log what was recorded."""
        self.writer.close()
        total = sum(self.counts.values())
        # printed, not logged: the ROS context is usually shut down by now (no /rosout)
        print(f"recorder: bag closed: {total} messages on {len(self.counts)} topics", flush=True)


def main(args: list[str] | None = None) -> None:
    with lifecycle.node_process() as stopping:  # later signals are ignored: close() always finishes the bag
        lifecycle.init(args)
        node = None
        try:
            if not stopping.is_set():
                node = RecorderNode()
                lifecycle.spin([node], stopping, SingleThreadedExecutor())
        finally:
            if node is not None:
                node.close()
            lifecycle.bound_teardown()  # the bag is complete; the DDS teardown may not hold the exit up
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    main()

"""foxglove_bridge node: a Foxglove live view of the swarm without apt ROS (foxglove-sdk from PyPI).

Topics are discovered like the recorder's (``topic_pattern``, every ``discovery_period`` wall s)
and advertised as Foxglove WebSocket channels whose schema is the full ros2msg definition (the
MCAP convention: the type, then each dependency after a ``====`` line and ``MSG: pkg/Type``). A
topic is subscribed (raw, with the QoS its publishers offer) once a client subscribes to its
channel, so the bridge costs next to nothing while nobody watches; every message is forwarded
unchanged (ROS 2 CDR). Log times are the node's ROS time (simulated with ``use_sim_time``, the
default), and that time is broadcast to the clients (time capability), so the Foxglove timeline
follows the simulation.

Transient-local topics (terrain and obstacle markers, plans, paths, the scenario) are published
once: the first subscriber gets them from DDS, later ones the last message the bridge kept, so
a viewer opened mid-run still sees the world. SIGINT/SIGTERM stop the server and exit 0.
"""

from __future__ import annotations

import collections
import re
import sys
from dataclasses import dataclass

import foxglove
import rclpy
from foxglove.websocket import Capability, ChannelView, Client, ServerListener
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosbags.typesys.store import Typestore

from swarm_bringup.bringup_parameters import FOXGLOVE_PARAMETERS
from swarm_bringup.recorder_node import (
    forwardable_topics,
    matching_qos,
    message_class,
    swarm_typestore,
)
from swarm_node import lifecycle
from swarm_node.ros_parameters import declare

SERVER_NAME = "swarm"
TIME_PERIOD = 0.05  # wall s between time broadcasts (and latched-message replays)
DEPTH = 100  # history of each raw subscription


def ros2msg_schema(typestore: Typestore, type_name: str) -> foxglove.Schema:
    """Foxglove schema of a ROS 2 type: name 'pkg/msg/Type', encoding ros2msg, the full definition
    with its dependencies (rosbags' typestore; KeyError for an unknown type)."""
    text, _ = typestore.generate_msgdef(type_name, ros_version=2)
    return foxglove.Schema(name=type_name, encoding="ros2msg", data=text.encode())


def viewer_urls(address: str, port: int) -> tuple[str, str]:
    """(Foxglove app URL, plain ws:// URL) of a server; a wildcard address is shown as 127.0.0.1."""
    host = "127.0.0.1" if address in ("", "0.0.0.0", "::") else address
    host = f"[{host}]" if ":" in host else host
    ws = f"ws://{host}:{port}"
    return f"https://app.foxglove.dev/?ds=foxglove-websocket&ds.url={ws}", ws


@dataclass
class Forward:
    """One forwarded topic: its Foxglove channel, how to subscribe to it, the ROS subscription once a
    client asked for the channel and, if transient-local, the last message."""

    channel: foxglove.Channel
    msg_type: type
    qos: QoSProfile
    subscription: object | None = None
    last: tuple[bytes, int] | None = None

    @property
    def latched(self) -> bool:
        return self.qos.durability == DurabilityPolicy.TRANSIENT_LOCAL


class SubscribeListener(ServerListener):
    """Collects the channels clients subscribe to (called from the server's threads)."""

    def __init__(self) -> None:
        self.subscribed: collections.deque[int] = collections.deque()

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.subscribed.append(channel.id)


class FoxgloveBridge(Node):
    """Raw subscriptions to every matching topic, logged straight onto Foxglove channels."""

    def __init__(self) -> None:
        super().__init__("foxglove_bridge")
        settings = declare(self, FOXGLOVE_PARAMETERS)
        if "use_sim_time" not in getattr(self, "_parameter_overrides", {}):  # rclpy keeps -p/params-file here
            self.set_parameters([Parameter("use_sim_time", value=True)])  # default: the simulator's /clock
        port, address, period = settings["port"], settings["address"], float(settings["discovery_period"])
        try:
            self.pattern = re.compile(settings["topic_pattern"])
        except re.error as error:
            raise ValueError(f"parameter topic_pattern: {error}") from None
        self.typestore = swarm_typestore()
        self.forwards: dict[str, Forward] = {}
        self.skipped: set[str] = set()
        self.by_channel: dict[int, Forward] = {}
        self.listener = SubscribeListener()
        self.fox_context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name=SERVER_NAME, host=address, port=port,
                                                capabilities=[Capability.Time], server_listener=self.listener,
                                                context=self.fox_context)
        except RuntimeError as error:
            raise ValueError(f"cannot serve on {address}:{port}: {error}") from None
        steady = Clock(clock_type=ClockType.STEADY_TIME)  # the simulated clock may hold at 0
        self.create_timer(period, self._discover, clock=steady)
        self.create_timer(TIME_PERIOD, self._tick, clock=steady)
        app, ws = viewer_urls(address, self.server.port)
        clock = "simulated" if self.get_parameter("use_sim_time").value else "wall"
        print(f"foxglove_bridge: Foxglove WebSocket server on {ws} ({clock} time)\n"
              f"foxglove_bridge: open {app}", flush=True)

    def _discover(self) -> None:
        try:
            self._advertise_new_topics()
        except RCLError:
            if rclpy.ok(context=self.context):
                raise  # a real failure; during shutdown the graph is simply gone

    def _advertise_new_topics(self) -> None:
        known = len(self.forwards)
        for topic, type_name in forwardable_topics(self.get_topic_names_and_types(), self.pattern,
                                                   [*self.forwards, *self.skipped]):
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            try:
                msg_type = message_class(type_name)
                schema = ros2msg_schema(self.typestore, type_name)
            except (ImportError, AttributeError, KeyError, ValueError) as error:
                self.get_logger().warn(f"cannot forward {topic} ({type_name}): {error!r}")
                self.skipped.add(topic)
                continue
            qos = matching_qos(infos, DEPTH)
            channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self.fox_context)
            self.forwards[topic] = self.by_channel[channel.id()] = Forward(channel, msg_type, qos)
        if len(self.forwards) > known:
            self.get_logger().info(f"advertising {len(self.forwards)} topics")

    def _forward(self, forward: Forward, data: bytes) -> None:
        stamp = self.get_clock().now().nanoseconds
        if forward.latched:
            forward.last = (data, stamp)
        if forward.channel.has_sinks():
            forward.channel.log(data, log_time=stamp)

    def _tick(self) -> None:
        """Broadcast the current (simulated) time; subscribe to what clients asked for, re-send
        latched messages to later subscribers."""
        now = self.get_clock().now().nanoseconds
        if now > 0:  # also when unchanged (a paused or ended simulation): clients that join need it
            self.server.broadcast_time(now)
        while self.listener.subscribed:
            forward = self.by_channel.get(self.listener.subscribed.popleft())
            if forward is None:
                continue
            if forward.subscription is None:  # the first client: subscribe (DDS delivers latched history)
                topic = forward.channel.topic()
                forward.subscription = self.create_subscription(
                    forward.msg_type, topic, lambda data, forward=forward: self._forward(forward, data),
                    forward.qos, raw=True)
            elif forward.last is not None:  # a later client: the latched message it missed
                forward.channel.log(forward.last[0], log_time=forward.last[1])

    def close(self) -> None:
        """Stop the WebSocket server (clients are disconnected, the port is released)."""
        self.server.stop()  # the ROS context may be shut down already: print, do not log to /rosout
        subscribed = sum(f.subscription is not None for f in self.forwards.values())
        print(f"foxglove_bridge: server stopped ({len(self.forwards)} topics advertised, {subscribed} subscribed)",
              flush=True)


def main(args: list[str] | None = None) -> None:
    with lifecycle.node_process() as stopping:  # SIGINT/SIGTERM: a quiet exit 0, later signals ignored
        lifecycle.init(args)
        node = None
        try:
            if not stopping.is_set():
                node = FoxgloveBridge()
                lifecycle.spin([node], stopping, SingleThreadedExecutor())
        except ValueError as error:
            if stopping.is_set():
                return
            print(f"foxglove_bridge: {error}", file=sys.stderr)
            raise SystemExit(2) from None
        finally:
            lifecycle.bound_teardown()
            if node is not None:
                node.close()
                node.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    main()

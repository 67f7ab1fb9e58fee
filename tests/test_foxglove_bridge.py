"""The Foxglove bridge end to end: a publisher process (UavState, MarkerArray live and latched,
/clock), the bridge as its own process, and WebSocket clients speaking the Foxglove protocol that
check the server info, the advertised ros2msg schemas and the CDR messages (decoded with the
advertised definitions alone), the latched message for a late viewer, the log times and the time
broadcast, then SIGINT (once, and twice as Ctrl-C plus the launcher deliver it): exit 0, port closed.

Run as a script (``python tests/test_foxglove_bridge.py publish``), this file is the publisher."""

from __future__ import annotations

import json
import re
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
REPO, HELPERS = TESTS.parent, TESTS / "ros_helpers"
SIM_TIME = 4242_500_000_000  # ns on the publisher's /clock
SEPARATOR = "=" * 80
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
TOPICS = ("/uav0/state", "/world/markers", "/world/markers_static")
PUBLISHED = ("/clock", *TOPICS)
SCHEMAS = {"/uav0/state": "swarm_msgs/msg/UavState", "/world/markers": "visualization_msgs/msg/MarkerArray",
           "/world/markers_static": "visualization_msgs/msg/MarkerArray"}


def sample_markers(namespace: str, count: int):
    """A MarkerArray of ``count`` line strips in ``namespace`` (frame world, 3 points each)."""
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray

    markers = []
    for index in range(count):
        marker = Marker(ns=namespace, id=index, type=Marker.LINE_STRIP, action=Marker.ADD)
        marker.header.frame_id = "world"
        marker.pose.orientation.w = 1.0
        marker.scale.x = 30.0
        marker.color.g = marker.color.a = 1.0
        marker.points = [Point(x=float(k), y=10.0 * index, z=100.0 + k) for k in range(3)]
        markers.append(marker)
    return MarkerArray(markers=markers)


def publish() -> None:
    """The publisher process: /clock at SIM_TIME, the sample UavState and live markers every 0.1 s,
    static markers once (transient-local, like world_sim's)."""
    sys.path.insert(0, str(HELPERS))
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rosgraph_msgs.msg import Clock
    from sample_messages import sample_messages
    from visualization_msgs.msg import MarkerArray

    import swarm_topics as topics
    from swarm_msgs.msg import UavState

    rclpy.init()
    node = rclpy.create_node("foxglove_test_publisher")
    state = sample_messages()["state"]
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = divmod(SIM_TIME, 10**9)
    clock_pub = node.create_publisher(Clock, topics.CLOCK, topics.CLOCK_QOS)
    state_pub = node.create_publisher(UavState, topics.uav_state(0), topics.CONTROL_QOS)
    marker_pub = node.create_publisher(MarkerArray, topics.MARKERS, topics.EVENT_QOS)
    static_pub = node.create_publisher(MarkerArray, topics.MARKERS_STATIC, topics.PLAN_QOS)
    static_pub.publish(sample_markers("terrain", 1))
    live = sample_markers("planned_paths", 2)

    def tick() -> None:
        clock_pub.publish(clock)
        state_pub.publish(state)
        marker_pub.publish(live)

    node.create_timer(0.1, tick)
    print("publishing", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def port_open(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
        return True
    except OSError:
        return False


def typestore_from_schemas(channels: list[dict]):
    """A rosbags typestore knowing only what the advertised ros2msg schemas define."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    typestore = get_typestore(Stores.EMPTY)
    types = {}
    for channel in channels:
        main, *dependencies = channel["schema"].split(f"\n{SEPARATOR}\n")
        types.update(get_types_from_msg(main, channel["schemaName"]))
        for section in dependencies:
            header, _, text = section.partition("\n")
            assert header.startswith("MSG: "), header
            package, name = header[len("MSG: "):].split("/")
            types.update(get_types_from_msg(text, f"{package}/msg/{name}"))
    typestore.register(types)
    return typestore


class Bridge:
    """The bridge as its own process (its own process group)."""

    def __init__(self, extra: list[str]) -> None:
        from process_tools import JsonLines, die_with_parent

        self.port = free_port()
        self.process = subprocess.Popen(
            [sys.executable, "-m", "swarm_bringup.foxglove_bridge", "--ros-args", "-p", f"port:={self.port}", *extra],
            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
            preexec_fn=die_with_parent)
        self.output = JsonLines(self.process)
        # Viewers connect once the publisher's topics are advertised: foxglove-sdk 0.30.3 sends an
        # advertisement before it registers the channel for the client, so a client that subscribes
        # at once to a channel created while it is connected may be refused ("Unknown channel ID").
        deadline = time.monotonic() + 20.0
        while max(map(int, re.findall(r"advertising (\d+) topics", self.output.output())), default=0) < len(PUBLISHED):
            assert self.process.poll() is None and time.monotonic() < deadline, self.output.output()
            time.sleep(0.05)

    def interrupt(self, signals: int = 1) -> tuple[int, str]:
        """SIGINT ``signals`` times 50 ms apart; (exit code, output)."""
        for index in range(signals):
            if index:
                time.sleep(0.05)
            self.process.send_signal(signal.SIGINT)
        code = self.process.wait(timeout=10)
        self.output.join(5)
        return code, self.output.output()


class Viewer:
    """A Foxglove WebSocket client: control messages, time broadcasts and message data."""

    def __init__(self, port: int) -> None:
        from ws_client import WebSocketClient

        self.client = WebSocketClient("127.0.0.1", port, SUBPROTOCOLS)
        self.server_info: dict = {}
        self.channels: dict[str, dict] = {}
        self.times: list[int] = []
        self.subscriptions = 0

    def text(self, timeout: float = 5.0) -> dict:
        """The next JSON control message (binary frames in between: time broadcasts are kept)."""
        from ws_client import OP_TEXT

        deadline = time.monotonic() + timeout
        while True:
            opcode, payload = self.client.receive(timeout=max(deadline - time.monotonic(), 0.01))
            if opcode == OP_TEXT:
                return json.loads(payload)
            self._binary(payload)

    def _binary(self, payload: bytes) -> tuple[int, int, bytes] | None:
        if payload[0] == 0x02:  # time: uint64 LE ns
            self.times.append(struct.unpack_from("<Q", payload, 1)[0])
        elif payload[0] == 0x01:  # messageData: subscription id uint32 LE, log time uint64 LE, payload
            subscription, log_time = struct.unpack_from("<IQ", payload, 1)
            return subscription, log_time, payload[13:]
        return None

    def advertised(self, topics: tuple[str, ...], timeout: float = 15.0) -> None:
        """Read serverInfo and advertisements until every topic of ``topics`` has a channel."""
        deadline = time.monotonic() + timeout
        while not set(topics) <= set(self.channels):
            message = self.text(timeout=max(deadline - time.monotonic(), 0.01))
            if message["op"] == "serverInfo":
                self.server_info = message
            elif message["op"] == "advertise":
                self.channels.update({channel["topic"]: channel for channel in message["channels"]})

    def messages(self, topics: tuple[str, ...], timeout: float = 10.0) -> dict[str, list[tuple[int, bytes]]]:
        """Subscribe to ``topics``; (log time, CDR payload) per topic until each has one message."""
        from ws_client import OP_BINARY, OP_TEXT

        ids = {self.subscriptions + index + 1: topic for index, topic in enumerate(topics)}
        self.subscriptions += len(topics)
        self.client.send_text(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": index, "channelId": self.channels[topic]["id"]} for index, topic in ids.items()]}))
        received: dict[str, list[tuple[int, bytes]]] = {topic: [] for topic in topics}
        deadline = time.monotonic() + timeout
        while not all(received.values()) or not self.times:
            left = deadline - time.monotonic()
            assert left > 0, f"nothing on {[t for t, m in received.items() if not m]} (time broadcasts: {self.times})"
            try:
                opcode, payload = self.client.receive(timeout=left)
            except TimeoutError:
                continue
            if opcode == OP_BINARY and (data := self._binary(payload)) is not None and data[0] in ids:
                received[ids[data[0]]].append(data[1:])
            elif opcode == OP_TEXT:
                assert json.loads(payload)["op"] in ("advertise", "unadvertise", "status"), payload
        return received


@pytest.fixture(scope="module")
def publisher():
    from process_tools import JsonLines, die_with_parent, stop_process_groups

    process = subprocess.Popen([sys.executable, __file__, "publish"], cwd=REPO, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, start_new_session=True,
                               preexec_fn=die_with_parent)
    output = JsonLines(process)
    deadline = time.monotonic() + 15.0
    while "publishing" not in output.output():
        assert process.poll() is None and time.monotonic() < deadline, output.output()
        time.sleep(0.05)
    yield process
    stop_process_groups([process])


@pytest.fixture
def bridges():
    """Start bridges (``bridges(extra_ros_args)``) and viewers (``bridges.viewer(bridge)``); all closed at the end."""
    from process_tools import stop_process_groups

    started: list[Bridge] = []
    viewers: list[Viewer] = []

    class Factory:
        def __call__(self, extra: list[str]) -> Bridge:
            started.append(Bridge(extra))
            return started[-1]

        def viewer(self, bridge: Bridge) -> Viewer:
            viewers.append(Viewer(bridge.port))
            return viewers[-1]

    yield Factory()
    for viewer in viewers:
        viewer.client.close()
    stop_process_groups([bridge.process for bridge in started])


@pytest.mark.ros  # the module imports rclpy and foxglove (no DDS traffic here)
def test_pure_helpers():
    from rosbags.typesys import Stores, get_typestore

    from swarm_bringup.bringup_parameters import TOPIC_PATTERN
    from swarm_bringup.foxglove_bridge import forwardable_topics, ros2msg_schema, viewer_urls

    graph = [("/uav3/state", ["swarm_msgs/msg/UavState"]), ("/rosout", ["rcl_interfaces/msg/Log"]),
             ("/world/markers", ["visualization_msgs/msg/MarkerArray"]), ("/clock", ["rosgraph_msgs/msg/Clock"]),
             ("/swarm/odd", ["std_msgs/msg/String", "std_msgs/msg/Int32"]),
             ("/swarm/states", ["swarm_msgs/msg/SwarmState"]),  # (the /uavN/state messages again)
             ("/swarm/formation_status", ["swarm_msgs/msg/FormationStatusArray"]),  # (/uavN/formation_status)
             ("/swarm/commands", ["swarm_msgs/msg/SwarmCommand"])]
    assert forwardable_topics(graph, re.compile(TOPIC_PATTERN), known=["/clock"]) == [
        ("/uav3/state", "swarm_msgs/msg/UavState"), ("/world/markers", "visualization_msgs/msg/MarkerArray"),
        ("/swarm/commands", "swarm_msgs/msg/SwarmCommand")]
    schema = ros2msg_schema(get_typestore(Stores.ROS2_JAZZY), "nav_msgs/msg/Path")
    assert (schema.name, schema.encoding) == ("nav_msgs/msg/Path", "ros2msg")
    text = schema.data.decode()
    assert text.startswith("std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n")
    assert f"\n{SEPARATOR}\nMSG: geometry_msgs/PoseStamped\n" in text and text.count("MSG: std_msgs/Header") == 1
    assert viewer_urls("127.0.0.1", 8765) == (
        "https://app.foxglove.dev/?ds=foxglove-websocket&ds.url=ws://127.0.0.1:8765", "ws://127.0.0.1:8765")
    assert viewer_urls("0.0.0.0", 9000)[1] == "ws://127.0.0.1:9000"


@pytest.mark.ros
@pytest.mark.slow
def test_bridge_forwards_cdr_with_ros2msg_schemas_and_stops_on_sigint(publisher, bridges):
    began = time.time_ns()
    bridge = bridges(["-p", "use_sim_time:=false"])
    viewer = bridges.viewer(bridge)
    viewer.advertised(TOPICS)
    assert viewer.client.subprotocol == "foxglove.sdk.v1"
    info = viewer.server_info
    assert info["name"] == "swarm" and "time" in info["capabilities"], info
    for topic, type_name in SCHEMAS.items():
        channel = viewer.channels[topic]
        assert (channel["encoding"], channel["schemaEncoding"], channel["schemaName"]) == ("cdr", "ros2msg",
                                                                                          type_name), channel
    state_schema = viewer.channels["/uav0/state"]["schema"]
    assert state_schema.startswith("uint8 MODE_IDLE=0\n") and "\nint32 plan_id\n" in state_schema
    for dependency in ("std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Point", "geometry_msgs/Vector3"):
        assert f"\n{SEPARATOR}\nMSG: {dependency}\n" in state_schema, dependency
    assert "\nMSG: visualization_msgs/Marker\n" in viewer.channels["/world/markers"]["schema"]

    received = viewer.messages(TOPICS)
    typestore = typestore_from_schemas(list(viewer.channels[t] for t in TOPICS))
    log_time, payload = received["/uav0/state"][-1]
    assert began - 10**9 < log_time < time.time_ns() + 10**9  # wall time (use_sim_time false)
    state = typestore.deserialize_cdr(payload, "swarm_msgs/msg/UavState")
    assert (state.uav_id, state.position.x, state.position.y, state.velocity.z, state.airspeed, state.mode) == (
        7, 1000.5, -20.25, -1.5, 41.5, 2)
    assert (state.header.stamp.sec, state.header.stamp.nanosec, state.header.frame_id) == (12, 500, "world")
    live = typestore.deserialize_cdr(received["/world/markers"][-1][1], "visualization_msgs/msg/MarkerArray")
    assert [(m.ns, m.id, len(m.points)) for m in live.markers] == [("planned_paths", 0, 3), ("planned_paths", 1, 3)]
    assert live.markers[1].points[2].y == 10.0 and live.markers[1].points[2].z == 102.0
    static = typestore.deserialize_cdr(received["/world/markers_static"][0][1], "visualization_msgs/msg/MarkerArray")
    assert [m.ns for m in static.markers] == ["terrain"]
    assert abs(viewer.times[-1] - time.time_ns()) < 5 * 10**9
    # a second viewer, long after the static markers were published once: the bridge re-sends them
    later = bridges.viewer(bridge)
    later.advertised(TOPICS)
    again = later.messages(("/world/markers_static",))["/world/markers_static"][0][1]
    assert [m.ns for m in typestore.deserialize_cdr(again, "visualization_msgs/msg/MarkerArray").markers] == [
        "terrain"]

    code, output = bridge.interrupt()
    assert code == 0, output
    assert "Traceback" not in output and "server stopped" in output, output
    assert f"https://app.foxglove.dev/?ds=foxglove-websocket&ds.url=ws://127.0.0.1:{bridge.port}" in output
    assert not port_open(bridge.port)


@pytest.mark.ros
@pytest.mark.slow
def test_bridge_logs_and_broadcasts_simulated_time_and_survives_a_double_sigint(publisher, bridges):
    bridge = bridges([])  # use_sim_time defaults to true
    viewer = bridges.viewer(bridge)
    viewer.advertised(("/uav0/state", "/clock"))
    received = viewer.messages(("/uav0/state",))
    assert {log_time for log_time, _ in received["/uav0/state"]} == {SIM_TIME}
    assert set(viewer.times) == {SIM_TIME}
    code, output = bridge.interrupt(signals=2)  # Ctrl-C to the whole group, then the launcher's SIGINT
    assert code == 0, output
    assert "Traceback" not in output and "(simulated time)" in output, output
    assert re.search(r"\d+ topics advertised, 1 subscribed", output), output  # only what a viewer asked for
    assert not port_open(bridge.port)


if __name__ == "__main__" and sys.argv[1:] == ["publish"]:
    publish()

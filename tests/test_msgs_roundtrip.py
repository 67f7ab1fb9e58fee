"""Every swarm_msgs type crosses a process boundary over Fast DDS with its field values intact."""

from __future__ import annotations

import math
import subprocess
import sys
import time

import pytest
from conftest import HELPERS

pytestmark = pytest.mark.ros


def test_every_message_type_round_trips_between_processes():
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sample_messages import sample_messages

    expected = sample_messages()
    publisher = subprocess.Popen([sys.executable, str(HELPERS / "publish_samples.py")], stdout=subprocess.PIPE,
                                 text=True)
    rclpy.init()
    node = rclpy.create_node("sample_checker")
    received: dict[str, object] = {}
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    try:
        for name, msg in expected.items():
            node.create_subscription(type(msg), f"/roundtrip/{name}",
                                     lambda m, name=name: received.setdefault(name, m), qos)
        deadline = time.monotonic() + 30.0
        while len(received) < len(expected) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        publisher.terminate()
        publisher.wait(timeout=10)
    assert sorted(received) == sorted(expected)
    for name, msg in expected.items():
        assert received[name] == msg, name
    state = received["state"]
    assert (state.uav_id, state.position.y, state.velocity.z, state.mode) == (7, -20.25, -1.5, 2)
    plan = received["plan"]
    assert plan.seed == 123456789012 and plan.algorithm == "fovppso" and list(plan.uav_ids) == [0, 3]
    assert [p.pose.position.x for p in plan.paths[1].poses] == [5.0, 6.0, 7.0]
    assert math.isinf(plan.costs[1].min_obstacle_clearance) and plan.costs[1].constraint_violations == 2
    assert list(plan.costs[1].violation_kinds) == ["climb", "separation"]
    assert list(plan.costs[1].violation_legs) == [0, -1] and list(plan.costs[1].violation_others) == [-1, 4]
    assert received["progress"].fractional_order == pytest.approx(0.63)
    assert received["obstacles"].dynamic_obstacles[0].velocity.y == 50.0
    assert list(received["status"].neighbours_heard) == [3, 7]
    assert received["event"].kind == 3
    assert list(received["swarm_state"].uav_ids) == [7, 8] and list(received["swarm_state"].modes) == [2, 3]
    assert list(received["swarm_state"].positions)[3:] == [1.0, 2.0, 3.0]
    assert list(received["swarm_command"].uav_ids) == [7, 8] and received["swarm_command"].accelerations[1].z == -9.5
    assert [s.uav_id for s in received["statuses"].statuses] == [5, 6] and received["statuses"].statuses[1].mode == 3
    assert received["sync"].pending_plan_id == 5 and received["sync"].effective_time.nanosec == 250


@pytest.mark.ros
def test_the_pure_mode_constants_are_the_message_constants():
    from swarm_msgs.msg import UavState
    from world_sim.uav_modes import UavMode

    assert {mode.name: int(mode) for mode in UavMode} == {
        name.removeprefix("MODE_"): getattr(UavState, name) for name in dir(UavState) if name.startswith("MODE_")}


@pytest.mark.ros
def test_the_event_kind_names_follow_the_message_constants():
    from swarm_msgs.msg import SwarmEvent
    from world_sim.health import EVENT_KINDS

    kinds = {getattr(SwarmEvent, name): name.removeprefix("KIND_") for name in dir(SwarmEvent)
             if name.startswith("KIND_")}
    assert len(EVENT_KINDS) == len(kinds) == max(kinds) + 1
    assert {value: EVENT_KINDS[value].replace(" ", "_").upper() for value in kinds} == {
        value: {"UAV": "SEPARATION", "DYNAMIC_OBSTACLE": "MOVING_OBSTACLE"}.get(name, name)
        for value, name in kinds.items()}

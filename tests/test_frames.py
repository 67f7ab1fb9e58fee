"""Frame conversion at the agent boundary: REP 105 body-frame twist of nav_msgs/Odometry into the world frame."""

from __future__ import annotations

import math

import numpy as np
import pytest
from nav_msgs.msg import Odometry

from swarm_msgs.msg import UavState
from uav_agent.agent_io import StateSample
from uav_agent.frames import body_to_world

HALF = math.sqrt(0.5)


@pytest.mark.parametrize(("quaternion", "body", "world"), [
    ((1.0, 0.0, 0.0, 0.0), (1.0, 2.0, 3.0), (1.0, 2.0, 3.0)),  # identity
    ((HALF, 0.0, 0.0, HALF), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),  # yaw +90°: forward is +y (north)
    ((HALF, 0.0, -HALF, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),  # pitch -90° about y: nose up, forward is +z
    ((0.0, 1.0, 0.0, 0.0), (0.0, 1.0, 1.0), (0.0, -1.0, -1.0)),  # roll 180°
    ((2.0 * HALF, 0.0, 0.0, 2.0 * HALF), (3.0, 4.0, 0.0), (-4.0, 3.0, 0.0)),  # not normalised: same rotation
])
def test_body_to_world_matches_hand_computed_rotations(quaternion, body, world) -> None:
    assert np.allclose(body_to_world(quaternion, body), world, atol=1e-12)


@pytest.mark.parametrize("quaternion", [(0.0, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 1.0)])
def test_an_unusable_attitude_is_refused(quaternion) -> None:
    with pytest.raises(ValueError, match="quaternion"):
        body_to_world(quaternion, (1.0, 0.0, 0.0))


def test_odometry_becomes_a_world_frame_state_sample() -> None:
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 500_000_000
    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = 100.0, 200.0, 300.0
    yaw = math.radians(30.0)
    msg.pose.pose.orientation.w, msg.pose.pose.orientation.z = math.cos(yaw / 2), math.sin(yaw / 2)
    msg.twist.twist.linear.x, msg.twist.twist.linear.z = 50.0, 2.0  # forward 50 m/s, climbing 2 m/s
    sample = StateSample.from_odometry(4, msg, plan_id=7)
    assert sample.uav_id == 4 and sample.plan_id == 7 and sample.mode == UavState.MODE_FLYING
    assert sample.stamp.sec == 12 and sample.stamp.nanosec == 500_000_000
    assert np.allclose(sample.position, [100.0, 200.0, 300.0])
    assert np.allclose(sample.velocity, [50.0 * math.cos(yaw), 50.0 * math.sin(yaw), 2.0])

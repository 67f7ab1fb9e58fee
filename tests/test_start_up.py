"""Lockstep start-up: a node the world waits for (start_after_subscribers) gets the states of
t = 0 even when it subscribes last, after the plan and every agent's first command, with the
start-up heartbeats far apart. The plan and the agents are played by this test (zero commands)."""

from __future__ import annotations

import subprocess
import time

import pytest
from conftest import REPO
from process_tools import die_with_parent
from run_processes import command, describe, specs

pytestmark = pytest.mark.ros

SCENARIO = REPO / "config" / "scenario1.yaml"
N_UAVS = 9


def test_an_awaited_late_subscriber_gets_the_states_of_t0(tmp_path):
    import rclpy
    from geometry_msgs.msg import Vector3
    from rclpy.executors import SingleThreadedExecutor

    import swarm_topics as topics
    from swarm_msgs.msg import SwarmCommand, SwarmPlan, SwarmState
    from world_sim.messages import seconds_of

    def stamp_of(msg) -> float:
        return round(seconds_of(msg.header.stamp), 6)

    log = open(tmp_path / "world.log", "w")
    description = describe(SCENARIO, tmp_path / "run", "--timeout", "1.0", "--set", "world_sim:wait_for_planner:=false",
                           "--set", "world_sim:heartbeat_period:=60.0",
                           "--set", "world_sim:planning_heartbeat_period:=60.0",
                           "--set", "world_sim:start_after_subscribers:=[late_listener]")
    world = subprocess.Popen(command(specs(description)["world_sim"]), cwd=REPO, stdout=log,
                             stderr=subprocess.STDOUT, preexec_fn=die_with_parent)  # the run's world alone
    log.close()
    rclpy.init()
    executor = SingleThreadedExecutor()
    try:
        agents = rclpy.create_node("test_agents")
        executor.add_node(agents)
        answered: list[float] = []
        commands = agents.create_publisher(SwarmCommand, topics.SWARM_COMMANDS, topics.CONTROL_QOS)

        def answer(msg: SwarmState) -> None:
            answered.append(stamp_of(msg))
            commands.publish(SwarmCommand(header=msg.header, uav_ids=list(msg.uav_ids),
                                          accelerations=[Vector3() for _ in msg.uav_ids]))

        agents.create_subscription(SwarmState, topics.SWARM_STATES, answer, topics.CONTROL_QOS)
        plan_pub = agents.create_publisher(SwarmPlan, topics.PLAN, topics.PLAN_QOS)
        plan_pub.publish(SwarmPlan(plan_id=0, algorithm="test", uav_ids=list(range(N_UAVS))))

        def spin_until(condition, timeout: float, what: str) -> None:
            deadline = time.monotonic() + timeout
            while not condition():
                if time.monotonic() > deadline:
                    raise AssertionError(f"timed out waiting for {what}; world log:\n"
                                         f"{(tmp_path / 'world.log').read_text()[-2000:]}")
                executor.spin_once(timeout_sec=0.05)

        spin_until(lambda: answered, 60.0, "the first states")
        settle = time.monotonic() + 2.0
        spin_until(lambda: time.monotonic() > settle, 5.0, "two seconds")
        assert set(answered) == {0.0}, "the world started before the awaited node subscribed"

        late = rclpy.create_node("late_listener")
        executor.add_node(late)
        seen: list[float] = []
        late.create_subscription(SwarmState, topics.SWARM_STATES, lambda msg: seen.append(stamp_of(msg)),
                                 topics.CONTROL_QOS)
        spin_until(lambda: seen and seen[-1] >= 1.0, 30.0, "the states up to t = 1 s at the late listener")
        assert seen[0] == 0.0
        assert sorted(set(seen)) == [round(0.1 * k, 6) for k in range(11)]
    finally:
        executor.shutdown()
        rclpy.try_shutdown()
        world.terminate()
        world.wait(timeout=15)

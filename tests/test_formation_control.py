"""The flown formation controller (issue #15): leader reference, its delay margin, relative metrics,
and closed-loop flights in lockstep with a slowed leader and beyond the margin."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from swarm_analysis.bench.formation import controller_config, link_settings
from swarm_analysis.closed_loop import FlightSettings, fly_formation
from swarm_bringup.run_metrics import RunTrace, relative_errors, relative_formation_metrics
from swarm_planner.mission.planning import plan_swarm
from uav_agent.agent_core import FormationAgent, LinkSettings
from uav_agent.delay_margin import leader_follower_margin
from uav_agent.formation_config import load_config, parse_config
from uav_agent.formation_controller import FormationGains, leader_corrected
from world_sim.scenario import load_scenario
from world_sim.timed_path import Reference

REPO = Path(__file__).resolve().parents[1]
CONFIG = load_config(REPO / "config" / "formation.yaml")


def test_leader_corrected_slot_is_the_plan_shifted_by_the_leaders_deviation():
    slot = Reference(np.array([100.0, 2000.0, 500.0]), np.array([40.0, 0.0, 0.0]), np.array([0.0, 0.1, 0.0]))
    leader_plan = Reference(np.array([100.0, 0.0, 500.0]), np.array([40.0, 0.0, 0.0]), np.zeros(3))
    ref = leader_corrected(slot, leader_plan, np.array([-200.0, 10.0, 505.0]), np.array([30.0, 1.0, 0.0]))
    np.testing.assert_allclose(ref.position, [-200.0, 2010.0, 505.0])  # 300 m behind, 10 m left, 5 m up
    np.testing.assert_allclose(ref.velocity, [30.0, 1.0, 0.0])
    np.testing.assert_allclose(ref.acceleration, [0.0, 0.1, 0.0])  # the plan's feedforward


def _straight(uav_offset_y: float) -> tuple[np.ndarray, np.ndarray]:
    return np.array([0.0, 100.0]), np.array([[0.0, uav_offset_y, 500.0], [4000.0, uav_offset_y, 500.0]])


def test_a_follower_hears_the_leader_and_tracks_its_deviation():
    config = dataclasses.replace(CONFIG, formation_gains=FormationGains(kp=0.02, kd=0.3, k1=0.0, k2=0.0))
    agent = FormationAgent(3, config, LinkSettings(tau=0.2, blend_time=0.0))
    assert agent.neighbour_ids == [1, 5] and agent.input_ids == [1, 5, 0]  # the leader 0 is no graph neighbour
    plan = {uav: _straight(2000.0 * uav) for uav in range(9)}
    assert agent.set_plan(0, plan) and agent.set_own_path(*plan[3], now=0.0)
    for stamp in (9.8, 9.9, 10.0):  # the leader flies 200 m behind its plan at 35 m/s
        agent.on_neighbour_state(0, stamp, np.array([40.0 * stamp - 200.0, 0.0, 500.0]), np.array([35.0, 0, 0]),
                                 now=10.0, mode=1)
    agent.on_own_state(10.0, np.array([400.0, 6000.0, 500.0]), np.array([40.0, 0.0, 0.0]))
    command = agent.command(10.0)
    # reference: own plan (400, 6000, 500) + leader deviation at t - tau: (-200, 0, 0), velocity (-5, 0, 0)
    np.testing.assert_allclose(command.acceleration, [0.02 * -200.0 + 0.3 * -5.0, 0.0, 0.0], atol=1e-12)
    assert command.leader_heard and command.formation_error == pytest.approx(0.0)
    np.testing.assert_allclose(command.plan_deviation, 0.0)
    slot_mode = FormationAgent(3, dataclasses.replace(config, reference="slot"), LinkSettings())
    assert slot_mode.input_ids == [1, 5]
    assert slot_mode.on_neighbour_state(0, 10.0, np.zeros(3), np.zeros(3), now=10.0) == "unknown_id"


def test_reference_key_is_validated():
    import yaml

    data = yaml.safe_load((REPO / "config" / "formation.yaml").read_text())
    assert parse_config(data).reference == "leader"
    del data["leader_follower"]["reference"]
    assert parse_config(data).reference == "leader"  # optional, the default
    data["leader_follower"]["reference"] = "virtual"
    with pytest.raises(ValueError, match=r"leader_follower\.reference"):
        parse_config(data)


def test_flown_margin_is_a_root_on_the_imaginary_axis():
    margin = leader_follower_margin(CONFIG.graph.laplacian, CONFIG.formation_gains, CONFIG.leader)
    g, s = CONFIG.formation_gains, 1j * margin.omega
    residual = s * s + g.kd * s + g.kp + margin.eigenvalue * (g.k2 * s + g.k1) * np.exp(-s * margin.tau)
    assert abs(residual) < 1e-9 and margin.tau == pytest.approx(1.655, abs=5e-4)
    no_coupling = leader_follower_margin(CONFIG.graph.laplacian, dataclasses.replace(g, k1=0.0, k2=0.0), 0)
    assert no_coupling.tau == np.inf  # independent PD trackers: no delay in the loop


def test_relative_errors_are_differences_of_the_deviations():
    deviations = np.array([[[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [np.nan] * 3]])
    np.testing.assert_allclose(relative_errors(deviations, [(1, 0), (2, 0)]), [[5.0, np.nan]])
    trace = RunTrace(np.zeros(0), np.zeros((0, 3, 3)), np.zeros((0, 3)), deviation_times=np.array([0.0, 1.0]),
                     deviations=np.array([[[0, 0, 0], [3, 4, 0], [0, 0, 1]], [[1, 0, 0], [1, 0, 0], [1, 0, 0]]],
                                         dtype=float))
    metrics = relative_formation_metrics(trace, [0, 1, 2], edges=[(0, 1), (0, 2)], leader=0)
    assert metrics["neighbour_relative_max_m"] == pytest.approx(5.0)
    assert metrics["neighbour_relative_rms_m"] == pytest.approx(np.sqrt((25 + 1 + 0 + 0) / 4))
    assert metrics["leader_relative_rms_m"] == metrics["neighbour_relative_rms_m"]  # star graph around 0


@pytest.fixture(scope="module")
def straight_paths():
    """Scenario 1's straight baseline plan (the disturbed scenario files share its UAVs)."""
    plan = plan_swarm(load_scenario(REPO / "config" / "scenario1.yaml"), method="straight")
    return {uav.uav_id: (uav.times, uav.waypoints) for uav in plan.uavs}


@pytest.mark.slow
def test_a_slowed_leader_slows_the_formation_only_with_the_leader_reference(straight_paths):
    """Leader capped at 28 m/s from t = 60 s: followers that follow it keep the shape, trackers of
    their own plans run away from it (the same seed, lockstep, 150 s)."""
    scenario, paths = load_scenario(REPO / "config" / "scenario_slowed_leader.yaml"), straight_paths
    settings = FlightSettings(duration=150.0)
    flown = {controller: fly_formation(scenario, controller_config(CONFIG, controller), paths,
                                       link_settings(CONFIG, "nominal", 1.0), seed=0, settings=settings)
             for controller in ("on", "off")}
    assert flown["on"]["leader_relative_max_m"] < 150.0  # the leader falls ~1 km behind its plan
    assert flown["off"]["leader_relative_max_m"] > 600.0
    assert flown["on"]["formation_rms_error_m"] > 300.0  # the whole formation is late: by design
    assert all(f["collisions"] == 0 and f["min_uav_separation_m"] > scenario.safety.uav for f in flown.values())


@pytest.mark.slow
def test_beyond_the_flown_margin_the_formation_degrades(straight_paths):
    """The same flight with the protocol delay at 0.5 and 1.2 times tau*_LF (calm air): errors of the
    last 100 s of 300."""
    paths = straight_paths
    scenario = load_scenario(REPO / "config" / "scenario1.yaml")
    margin = leader_follower_margin(CONFIG.graph.laplacian, CONFIG.formation_gains, CONFIG.leader).tau
    settings = FlightSettings(duration=300.0, settle_time=200.0)
    errors = {factor: fly_formation(scenario, CONFIG, paths, LinkSettings(tau=factor * margin),
                                    settings=settings)["neighbour_relative_max_m"] for factor in (0.5, 1.2)}
    assert errors[0.5] < 0.01 and errors[1.2] > 10.0  # settled to sub-mm against a growing oscillation


def test_grouped_agents_share_one_subscription_per_state_topic():
    from swarm_msgs.msg import SwarmState, UavState
    from uav_agent.agent_io import StateRouter

    class Recorder:
        def __init__(self):
            self.subscriptions, self.warnings = [], []

        def create_subscription(self, msg_type, topic, callback, qos):
            self.subscriptions.append((msg_type, topic, callback))

        def get_logger(self):
            return self

        def warn(self, text, throttle_duration_sec):
            self.warnings.append(text)

    router, first, second, seen = StateRouter(), Recorder(), Recorder(), []
    router.listen(first, 0, lambda sample: seen.append(("own", sample)), batched=False)
    router.listen(second, 0, lambda sample: seen.append(("follower", sample)), batched=False)
    router.listen(second, 1, lambda sample: seen.append(("own 1", sample)), batched=False)
    assert [topic for _, topic, _ in first.subscriptions] == ["/uav0/state"]
    assert [topic for _, topic, _ in second.subscriptions] == ["/uav1/state"]
    msg = UavState(uav_id=0, mode=1, plan_id=2)
    msg.position.x, msg.velocity.y = 5.0, 3.0
    first.subscriptions[0][2](msg)
    assert [who for who, _ in seen] == ["own", "follower"] and seen[0][1] is seen[1][1]
    assert seen[0][1].uav_id == 0 and seen[0][1].plan_id == 2 and seen[0][1].position.tolist() == [5.0, 0.0, 0.0]

    # state_input swarm_states: one /swarm/states subscription for the process, each state to its listeners
    router, node, seen = StateRouter(), Recorder(), []
    for uav_id in (3, 4):
        router.listen(node, uav_id, lambda sample, uav_id=uav_id: seen.append((uav_id, sample)), batched=True)
    router.listen(node, 3, lambda sample: seen.append(("neighbour of 4", sample)), batched=True)
    assert [(t, topic) for t, topic, _ in node.subscriptions] == [(SwarmState, "/swarm/states")]
    batch = SwarmState(uav_ids=[2, 3, 4, 9], positions=[float(i) for i in range(12)], velocities=[0.0] * 12,
                       modes=[1, 1, 3, 1], plan_id=5)
    node.subscriptions[0][2](batch)
    assert [who for who, _ in seen] == [3, "neighbour of 4", 4]
    own_3, own_4 = seen[0][1], seen[2][1]
    assert own_3.position.tolist() == [3.0, 4.0, 5.0] and own_3.plan_id == 5 and own_4.mode == 3
    assert seen[1][1] is own_3
    node.subscriptions[0][2](SwarmState(uav_ids=[3], positions=[1.0, 2.0]))  # too few values: dropped, counted
    assert router.malformed == 1 and len(seen) == 3 and "positions" in node.warnings[0]


def test_a_process_sends_its_agents_commands_of_one_stamp_as_one_message():
    from builtin_interfaces.msg import Time

    from swarm_msgs.msg import FormationStatus
    from uav_agent.agent_io import CommandBatch

    class Publisher:
        def __init__(self):
            self.sent = []

        def publish(self, msg):
            self.sent.append((msg.header.stamp.sec, list(msg.uav_ids), [a.z for a in msg.accelerations]))

    class StatusPublisher:
        def __init__(self):
            self.sent = []

        def publish(self, msg):
            self.sent.append((msg.header.stamp.sec, [status.uav_id for status in msg.statuses]))

    class FakeNode:
        def create_publisher(self, msg_type, topic, qos):
            return {"/swarm/commands": publisher, "/swarm/formation_status": statuses}[topic]

    publisher, statuses, batch = Publisher(), StatusPublisher(), CommandBatch()
    for uav_id in (0, 1, 2):
        batch.join(FakeNode(), uav_id)
    batch.answer(0, Time(sec=1), (0.0, 0.0, 1.0), FormationStatus(uav_id=0), wall=0.0)
    batch.answer(2, Time(sec=1), None, FormationStatus(uav_id=2), wall=0.0)  # arrived: answers without a command
    assert publisher.sent == statuses.sent == []  # UAV 1 has not answered t = 1 yet
    batch.answer(1, Time(sec=1), (0.0, 0.0, 2.0), wall=0.0)
    assert publisher.sent == [(1, [0, 1], [1.0, 2.0])]
    assert statuses.sent == [(0, [0, 2])]  # the statuses due at t = 1, with their header stamp (0 here)
    batch.answer(0, Time(sec=2), (0.0, 0.0, 3.0), wall=0.0)
    batch.answer(1, Time(sec=3), (0.0, 0.0, 4.0), wall=0.0)  # a newer stamp sends the older incomplete batch first
    assert publisher.sent[1:] == [(2, [0], [3.0])]
    batch.flush_stale(timeout=60.0, wall=1.0)
    assert len(publisher.sent) == 2  # not stale yet
    batch.flush_stale(timeout=0.5, wall=1.0)
    assert publisher.sent[2:] == [(3, [1], [4.0])]
    batch.answer(0, Time(sec=3), (0.0, 0.0, 5.0), wall=0.0)
    batch.answer(2, Time(sec=3), None, wall=0.0)
    assert publisher.sent[3:] == [(3, [0], [5.0])]
    batch.answer(1, Time(sec=3), (0.0, 0.0, 4.0), wall=0.0)  # the world asks again (start-up heartbeat): sent again
    assert publisher.sent[4:] == [(3, [1], [4.0])]
    batch.send_statuses([FormationStatus(uav_id=1, mode=2)])  # a holding agent's status goes out at once
    assert statuses.sent[1:] == [(0, [1])]


def test_the_agents_of_a_process_share_one_plan_subscription_and_its_paths():
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path as PathMsg

    from swarm_msgs.msg import SwarmPlan
    from uav_agent.agent_io import PLANS_KEPT, PlanStore

    class FakeNode:
        def __init__(self):
            self.subscriptions = []

        def create_subscription(self, msg_type, topic, callback, qos):
            self.subscriptions.append((msg_type, topic, callback))

    def plan_msg(plan_id, times):
        msg = SwarmPlan(plan_id=plan_id, uav_ids=[0, 1])
        for uav in (0, 1):
            poses = []
            for k, t in enumerate(times):
                pose = PoseStamped()
                pose.header.stamp.sec, pose.pose.position.x, pose.pose.position.y = t, 100.0 * k, 50.0 * uav
                poses.append(pose)
            msg.paths.append(PathMsg(poses=poses))
        return msg

    store, first, second, calls = PlanStore(), FakeNode(), FakeNode(), []
    store.listen(first, lambda: calls.append("first"))
    store.listen(second, lambda: calls.append("second"))
    assert [topic for _, topic, _ in first.subscriptions] == ["/swarm/plan"] and second.subscriptions == []
    first.subscriptions[0][2](plan_msg(1, [0, 10, 20]))
    assert calls == ["first", "second"]
    times, waypoints = store.plans[1][1]
    assert times.tolist() == [0.0, 10.0, 20.0] and waypoints[:, :2].tolist() == [[0, 50], [100, 50], [200, 50]]
    timed = store.timed(1, 10.0)
    assert store.timed(1, 10.0) is timed and store.timed(1, 0.0) is not timed  # built once per blend time
    agents = [FormationAgent(uav, CONFIG, LinkSettings(blend_time=10.0)) for uav in (0, 1)]
    assert all(agent.set_plan(1, timed) for agent in agents)
    assert agents[0].plan_paths[1] is agents[1].plan_paths[1]  # one path object for the process
    first.subscriptions[0][2](plan_msg(2, [0, 10, 10]))  # non-increasing times: rejected by every agent
    assert isinstance(store.timed(2, 10.0)[0], tuple) and not agents[0].set_plan(2, store.timed(2, 10.0))
    assert agents[0].dropped["plans_rejected"] == 2 and agents[0].plan_id == 1
    for plan_id in range(3, 3 + PLANS_KEPT):
        first.subscriptions[0][2](plan_msg(plan_id, [0, 10, 20]))
    assert sorted(store.plans) == list(range(3, 3 + PLANS_KEPT))


def test_shared_plan_paths_give_the_same_commands_as_each_agents_own():
    """The TimedPath memo and the shared paths change no number (loss and jitter on, chain of 9)."""
    from uav_agent.agent_core import timed_plan

    plan = {uav: (np.array([0.0, 40.0, 80.0, 200.0]),
                  np.array([[0, 100.0 * uav, 500], [1600, 100.0 * uav + 60, 520], [3200, 100.0 * uav, 500],
                            [8000, 100.0 * uav, 500]])) for uav in range(9)}
    link = LinkSettings(tau=0.25, extra_delay=0.05, delay_jitter=0.1, loss_probability=0.2, blend_time=10.0)

    def fly(paths_of):
        agents = [FormationAgent(uav, CONFIG, link, seed=3) for uav in range(9)]
        for agent in agents:
            assert agent.set_plan(0, paths_of()) and agent.set_own_path(*plan[agent.uav_id], now=0.0)
        commands = []
        for step in range(120):
            now = 0.1 * step
            states = {uav: (np.array([40.0 * now + 3 * np.sin(uav + now), 100.0 * uav + np.cos(now * uav), 500.0]),
                            np.array([40.0, 0.1 * uav, 0.0])) for uav in range(9)}
            for agent in agents:
                for sender in agent.input_ids:
                    agent.on_neighbour_state(sender, now, *states[sender], now=now, mode=1)
                agent.on_own_state(now, *states[agent.uav_id])
                command = agent.command(now)
                commands.append([*command.acceleration, command.formation_error, command.velocity_disagreement])
        return np.array(commands)

    shared = timed_plan(plan, link.blend_time)
    np.testing.assert_array_equal(fly(lambda: shared), fly(lambda: plan))

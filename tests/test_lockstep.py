"""Lockstep stepping: the rules of a step (pure), order-independent agents, and reproducible runs.

The end-to-end tests run the same scenario, seed and configuration twice through every process
and compare the outcomes: identical summary.json apart from wall-time fields, identical decoded
/uavN/state sequences in the two bags (the start-up heartbeat repeats the t = 0 state until
every node is ready, so consecutive repeats are collapsed before comparing, and the heartbeats
before the plan is out, plan_id -1, are left out: whether the recorder had subscribed by then is
start-up timing), whatever the speed cap and with two busy processes loading both cores.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO

from uav_agent.agent_core import FormationAgent, LinkSettings, message_uniform
from uav_agent.formation_config import load_config
from world_sim.lockstep import LockstepGate, PendingPlan, pace_delay, steps_per_period

WALL_FIELDS = {"wall_time_s", "real_time_factor", "launcher_wall_time_s", "ros_domain_id", "bag", "logs", "scenario",
               "requested_real_time_factor", "agents_per_process", "agent_topics", "process_exit_codes"}  # (layout)
SECOND = 1_000_000_000


def gate(**kwargs) -> LockstepGate:
    settings = {"agent_timeout": 2.0, "planner_timeout": 5.0, "plan_timeout": 60.0} | kwargs
    return LockstepGate(3, **settings)


def test_the_world_waits_for_a_command_of_this_instant_from_every_flying_agent():
    g = gate()
    g.begin(SECOND, wall=0.0, observation=False)
    active = np.array([True, True, False])  # UAV 2 has arrived: nobody waits for it
    g.command(0, SECOND)
    g.command(1, SECOND - SECOND // 10)  # a late answer to the previous instant does not count
    assert g.blockers(SECOND + SECOND // 10, active, wall=0.5) == ["command of UAV index 1"]
    g.command(1, SECOND)
    assert g.blockers(SECOND + SECOND // 10, active, wall=0.6) == []


def test_a_silent_agent_is_not_waited_for_after_its_timeout_and_rejoins_when_it_answers():
    g = gate()
    g.begin(SECOND, wall=10.0, observation=False)
    active = np.ones(3, bool)
    g.command(0, SECOND)
    g.command(1, SECOND)
    assert g.blockers(2 * SECOND, active, wall=11.9) == ["command of UAV index 2"]
    assert g.blockers(2 * SECOND, active, wall=12.1) == [] and g.newly_silent == [2]
    g.begin(2 * SECOND, wall=12.2, observation=False)
    g.command(0, 2 * SECOND)
    g.command(1, 2 * SECOND)
    assert g.blockers(3 * SECOND, active, wall=12.3) == [] and g.newly_silent == []  # still silent
    g.command(2, SECOND)  # an answer to an old instant (a backlog): still not waited for
    assert g.blockers(3 * SECOND, active, wall=12.3) == [] and g.silent[2]
    g.command(2, 2 * SECOND)  # it answers the current instant: waited for again from the next one
    g.begin(3 * SECOND, wall=12.4, observation=False)
    g.command(0, 3 * SECOND)
    g.command(1, 3 * SECOND)
    assert g.blockers(4 * SECOND, active, wall=12.5) == ["command of UAV index 2"]


def test_observations_wait_for_the_planner_and_a_pending_replan_for_its_plan():
    g = gate()
    for index in range(3):
        g.command(index, 10 * SECOND)
    g.begin(10 * SECOND, wall=0.0, observation=True)
    active = np.ones(3, bool)
    assert g.blockers(11 * SECOND, active, wall=0.1) == ["planner's answer to the obstacle observation"]
    g.planner_sync(10 * SECOND, PendingPlan(plan_id=1, effective_ns=20 * SECOND))
    assert g.blockers(11 * SECOND, active, wall=0.2) == []  # t0 = 20 s is still ahead
    g.begin(19 * SECOND, wall=1.0, observation=False)
    for index in range(3):
        g.command(index, 19 * SECOND)
    assert g.blockers(20 * SECOND, active, wall=1.1) == ["plan 1"]
    g.plan(1)
    assert g.blockers(20 * SECOND, active, wall=1.2) == []
    g.planner_sync(18 * SECOND, PendingPlan(plan_id=1, effective_ns=20 * SECOND))  # late, already served
    assert g.pending is None


def test_a_dead_planner_stops_being_waited_for():
    g = gate()
    for index in range(3):
        g.command(index, 0)
    g.begin(0, wall=0.0, observation=True)
    assert g.blockers(SECOND // 10, np.ones(3, bool), wall=5.1) == [] and g.planner_silent
    g.planner_sync(0, None)
    assert not g.planner_silent


def test_control_period_and_speed_cap():
    assert steps_per_period(0.1, 0.05) == 2 and steps_per_period(0.4, 0.05) == 8
    with pytest.raises(ValueError, match="whole multiple"):
        steps_per_period(0.12, 0.05)
    with pytest.raises(ValueError, match="> 0"):
        steps_per_period(0.0, 0.05)
    assert pace_delay(10.0, 0.0, 100.0, 101.0, real_time_factor=5.0) == pytest.approx(1.0)  # due at wall 102
    assert pace_delay(10.0, 0.0, 100.0, 103.0, real_time_factor=5.0) == 0.0
    assert pace_delay(10.0, 0.0, 100.0, 100.0, real_time_factor=0.0) == 0.0  # no cap


def test_message_draws_depend_on_the_message_not_on_the_arrival_order():
    assert message_uniform(1, 2, 3, 4.5, 0) == message_uniform(1, 2, 3, 4.5, 0)
    draws = [message_uniform(0, 1, 0, 0.1 * k, 0) for k in range(4000)]
    assert 0.0 <= min(draws) and max(draws) < 1.0 and abs(np.mean(draws) - 0.5) < 0.02
    assert message_uniform(0, 1, 0, 0.1, 0) != message_uniform(0, 1, 2, 0.1, 0)

    config = load_config(REPO / "config" / "formation.yaml")
    link = LinkSettings(loss_probability=0.3, extra_delay=0.2, delay_jitter=0.1)
    messages = [(n, 15.0 + 0.025 * k) for k in range(200) for n in (0, 3)]  # UAV 1's neighbours, not stale
    outcomes = []
    for order in (messages, messages[::-1], sorted(messages, key=lambda m: (m[0], -m[1]))):
        agent = FormationAgent(1, config, link, seed=7)
        for sender, stamp in order:
            agent.on_neighbour_state(sender, stamp, np.full(3, stamp), np.zeros(3), now=20.0)
        outcomes.append((dict(agent.dropped), sorted((p[0], p[1], p[2]) for p in agent.pending)))
    assert outcomes[0] == outcomes[1] == outcomes[2]
    assert 0.25 < outcomes[0][0]["injected_loss"] / len(messages) < 0.35


# ---- end to end -----------------------------------------------------------------------------------

LIGHT_PLANNER = ["--algorithm", "pso", "--set", "planner:max_iterations:=20", "--set", "planner:n_particles:=10",
                 "--set", "planner:replan_iterations:=10"]


def run_recorded(tmp_path: Path, name: str, *args: str, hog: bool = False) -> tuple[dict, dict]:
    """One recorded run; returns (summary, decoded /uavN/state sequences by topic)."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2 if hog else 0)]
    try:
        result = subprocess.run([sys.executable, "-m", "swarm_bringup.launcher", "run", *args, *LIGHT_PLANNER,
                                 "--record", str(tmp_path / name)], cwd=REPO, capture_output=True, text=True,
                                timeout=600)
    finally:
        for process in hogs:
            process.kill()
            process.wait()
    summary = json.loads((tmp_path / name / "summary.json").read_text())
    assert result.returncode in (0, 1), result.stdout[-2000:] + result.stderr[-2000:]
    assert set(summary["process_exit_codes"].values()) == {0}, summary["process_exit_codes"]
    return summary, decoded_states(tmp_path / name / "bag")


def decoded_states(bag: Path) -> dict[str, list[tuple]]:
    from rosbags.highlevel import AnyReader

    from swarm_bringup.recorder_node import swarm_typestore

    sequences: dict[str, list[tuple]] = {}
    with AnyReader([bag], default_typestore=swarm_typestore()) as reader:
        connections = [c for c in reader.connections if c.topic.endswith("/state")]
        for connection, _, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, connection.msgtype)
            row = (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.uav_id, msg.position.x, msg.position.y,
                   msg.position.z, msg.velocity.x, msg.velocity.y, msg.velocity.z, msg.heading,
                   msg.flight_path_angle, msg.airspeed, msg.mode, msg.plan_id)
            sequence = sequences.setdefault(connection.topic, [])
            if row[:2] == (0, 0) and row[-1] == -1:
                continue  # a heartbeat before the plan: recorded or not, depending on when the recorder subscribed
            if not sequence or sequence[-1] != row:  # the start-up heartbeat repeats t = 0
                sequence.append(row)
    return sequences


def assert_golden(summary: dict, name: str) -> None:
    """The non-wall fields of a run's summary equal those recorded before issue #23's refactor (tests/data/golden)."""
    golden = json.loads((REPO / "tests" / "data" / "golden" / f"{name}.json").read_text())["summary"]
    kept = {k: v for k, v in summary.items() if k not in WALL_FIELDS}
    assert kept == golden, {k: (kept.get(k), golden.get(k)) for k in kept.keys() | golden.keys()
                            if kept.get(k) != golden.get(k)}


def assert_same_run(first: tuple[dict, dict], second: tuple[dict, dict]) -> None:
    (summary_a, states_a), (summary_b, states_b) = first, second
    kept_a = {k: v for k, v in summary_a.items() if k not in WALL_FIELDS}
    kept_b = {k: v for k, v in summary_b.items() if k not in WALL_FIELDS}
    assert kept_a == kept_b
    assert sorted(states_a) == sorted(states_b) == [f"/uav{i}/state" for i in range(9)]
    for topic in states_a:
        assert states_a[topic] == states_b[topic], topic


@pytest.mark.ros
@pytest.mark.slow
def test_scenario1_with_loss_is_the_same_idle_loaded_capped_and_uncapped(tmp_path):
    args = ["config/scenario1.yaml", "--timeout", "40", "--set", "agent:loss_probability:=0.2"]
    idle = run_recorded(tmp_path, "idle", *args)
    assert idle[0]["samples"] == 401 and idle[0]["stepping"] == "lockstep" and idle[0]["control_period_s"] == 0.1
    assert idle[0]["stop_reason"] == "simulated-time timeout"
    assert_golden(idle[0], "scenario1-short")
    assert_same_run(idle, run_recorded(tmp_path, "loaded", *args, hog=True))
    # capped, and the 9 agents in one process on /swarm/states and /swarm/commands
    capped = run_recorded(tmp_path, "capped", *args, "--rtf", "5", "--agents-per-process", "9")
    assert capped[0]["agents_per_process"] == 9 and capped[0]["agent_topics"] == "swarm"
    assert_same_run(idle, capped)


@pytest.mark.ros
@pytest.mark.slow
def test_scenario2_with_a_replan_is_the_same_idle_and_loaded(tmp_path):
    # (0.1 s: the test above); the light planner's plan is not feasible for every UAV: flown all the same
    args = ["config/scenario2.yaml", "--timeout", "200", "--control-period", "0.2", "--allow-infeasible"]
    idle = run_recorded(tmp_path, "idle", *args)
    assert idle[0]["replans"] >= 1, idle[0]
    plans_flown = {row[-1] for row in idle[1]["/uav0/state"]}
    assert {0, 1} <= plans_flown  # the replan took effect in the states
    assert_golden(idle[0], "scenario2-short")
    assert_same_run(idle, run_recorded(tmp_path, "loaded", *args, hog=True))

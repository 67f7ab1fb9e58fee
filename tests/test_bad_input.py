"""Bad input never crashes and never passes silently: property-based scenario files and cost
inputs, CLI arguments of every subcommand (usage, exit 2), malformed messages (dropped, counted)."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from conftest import REPO
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarm_planner.mission import MissionContext, evaluate_paths
from uav_agent.agent_core import FormationAgent, LinkSettings
from uav_agent.formation_config import load_config
from world_sim.scenario import ScenarioError, parse_scenario

BASE = yaml.safe_load((REPO / "config" / "scenario2.yaml").read_text())


def _keys(data, prefix=""):
    """Every dotted key path of a nested mapping (lists indexed)."""
    if isinstance(data, dict):
        for key, value in data.items():
            path = f"{prefix}.{key}" if prefix else str(key)
            yield path, data, key
            yield from _keys(value, path)
    elif isinstance(data, list):
        for index, value in enumerate(data):
            yield from _keys(value, f"{prefix}[{index}]")


MAPPING_KEYS = [path for path, parent, _ in _keys(BASE) if isinstance(parent, dict)]


def _at(data, path):
    """(parent, key) of a dotted key path produced by _keys."""
    for candidate, parent, key in _keys(data):
        if candidate == path:
            return parent, key
    raise KeyError(path)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(MAPPING_KEYS),
       mutation=st.sampled_from(["delete", "unknown", "string", "negative", "null"]))
def test_every_malformed_scenario_names_file_and_key(path, mutation):
    data = copy.deepcopy(BASE)
    parent, key = _at(data, path)
    optional = key in ("description", "static_obstacles", "dynamic_obstacles", "role", "start_time",
                       "measurement_period", "maneuver")
    if mutation == "delete":
        del parent[key]
    elif mutation == "unknown":
        parent[f"{key}_typo"] = 1
    elif mutation == "string":
        parent[key] = "not valid"
    elif mutation == "negative":
        if not isinstance(parent[key], (int, float)) or isinstance(parent[key], bool):
            return
        parent[key] = -abs(parent[key]) - 1.0
    else:
        parent[key] = None
    try:
        parse_scenario(data, "bad.yaml")
    except ScenarioError as error:
        text = str(error)
        assert text.startswith("bad.yaml: ") and error.rule
        leaf = key if mutation != "unknown" else f"{key}_typo"
        assert str(leaf).split("[")[0] in text or error.key in text
        return
    # the only mutations that may stay valid: removing/nulling optional keys, or a value whose sign is free
    free_text = key in ("name", "description")
    assert (mutation in ("delete", "null") and optional) or mutation == "negative" or (
        mutation == "string" and free_text), (path, mutation)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 12), waypoints=st.integers(1, 6))
def test_cost_terms_are_finite_non_negative_and_shape_stable(seed, n, waypoints):
    from world_sim.scenario import load_scenario

    scenario = load_scenario(REPO / "config" / "scenario2.yaml")
    rng = np.random.default_rng(seed)
    low, high = scenario.flying_range[:, 0], scenario.flying_range[:, 1]
    paths = rng.uniform(low, high, size=(n, waypoints + 2, 3))
    paths[:, 0], paths[:, -1] = scenario.starts[0], scenario.goals[0]
    paths[0, 1] = paths[0, 0]  # a zero-length leg must not produce nan/inf either
    breakdown = evaluate_paths(paths, MissionContext.from_scenario(scenario))
    for name in ("fitness", "length", "f_le", "f_tr", "f_co", "constraint_penalty"):
        values = np.asarray(getattr(breakdown, name))
        assert values.shape == (n,) and np.all(np.isfinite(values)) and np.all(values >= 0), name


SWARM = [str(REPO / "scripts" / "swarm")]
PY = [sys.executable, "-m"]


@pytest.mark.parametrize("command", [
    SWARM,
    [*SWARM, "no-such-command"],
    [*PY, "swarm_bringup.launcher", "run"],
    [*PY, "swarm_bringup.launcher", "run", "config/scenario1.yaml", "--rtf", "-2"],
    [*PY, "swarm_bringup.launcher", "run", "config/scenario1.yaml", "--agents-per-process", "0"],
    [*PY, "swarm_bringup.launcher", "run", "config/scenario1.yaml", "--algorithm", "gradient"],
    [*PY, "swarm_bringup.launcher", "run", "config/scenario1.yaml", "--set", "nobody:x:=1"],
    [*PY, "swarm_bringup.launcher", "run", "config/no-such-file.yaml"],
    [*PY, "swarm_bringup.launcher", "run", "config/scenario1.yaml", "--formation", "config/none.yaml"],
    [*PY, "swarm_analysis.report", "config"],
    [*PY, "swarm_analysis.campaign_table6", "--scenario", "config/scenario1.yaml", "--seeds", "0"],
    [*PY, "swarm_analysis.campaign_table6", "--scenario", "config/no-such-file.yaml"],
    [*PY, "swarm_analysis.campaign_table1", "--trials", "0"],
    [*PY, "swarm_analysis.bench", "--variants", "twisted"],
    [*PY, "swarm_analysis.bench", "no-such-benchmark"],
    [*PY, "swarm_analysis.bench", "runtime", "--stepping", "free", "--cases", "9:1:max"],
    [*PY, "uav_agent.consensus_cli", "--config", "config/no-such-file.yaml"],
    [*PY, "uav_agent.consensus_cli", "--config", "config/scenario1.yaml"],
], ids=lambda c: " ".join(c[-3:]))
def test_bad_command_lines_exit_2_with_a_message(command):
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert (result.stderr or result.stdout).strip()


def test_shell_and_exec_run_a_command_in_the_set_up_environment(tmp_path):
    script = "import os, rclpy, swarm_topics, swarm_msgs.msg; print(os.environ['ROS_DOMAIN_ID'], os.getcwd())"
    ran = subprocess.run([*SWARM, "exec", sys.executable, "-c", script], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300)
    assert ran.returncode == 0, ran.stderr
    assert ran.stdout.split() == [os.environ["ROS_DOMAIN_ID"], str(tmp_path)]  # caller's domain and folder
    shell = subprocess.run([*SWARM, "shell", "-c", "test -n \"$AMENT_PREFIX_PATH\" && exit 7"], cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert shell.returncode == 7  # the command ran, sourced, and its status came back
    for bad in (["exec"], ["shell", "-c"], ["shell", "-x", "true"]):
        refused = subprocess.run([*SWARM, *bad], capture_output=True, text=True, timeout=300)
        assert refused.returncode == 2 and "usage" in refused.stderr


def test_run_refuses_a_formation_that_does_not_fit_the_scenario_before_starting(tmp_path):
    result = subprocess.run([*PY, "swarm_bringup.launcher", "run", "config/scenario1.yaml", "--formation",
                             "tests/data/formation30.yaml", "--out", str(tmp_path / "run")],
                            cwd=REPO, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert "tests/data/formation30.yaml" in result.stderr and "config/scenario1.yaml" in result.stderr
    assert "30 UAVs" in result.stderr and "9 UAVs" in result.stderr
    assert not (tmp_path / "run").exists()  # refused before any process started


def test_run_never_overwrites_a_recorded_bag(tmp_path):
    (tmp_path / "bag").mkdir()
    result = subprocess.run([*PY, "swarm_bringup.launcher", "run", "config/scenario1.yaml", "--record", str(tmp_path)],
                            cwd=REPO, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "exists already" in result.stderr
    assert list(tmp_path.iterdir()) == [tmp_path / "bag"]  # nothing started, nothing written


def _agent(**link) -> FormationAgent:
    return FormationAgent(1, load_config(REPO / "config" / "formation.yaml"), LinkSettings(**link), seed=3)


def test_malformed_messages_are_dropped_and_counted():
    agent = _agent()
    good = np.array([1.0, 2.0, 3.0])
    assert agent.on_neighbour_state(0, 10.0, np.array([np.nan, 0, 0]), good, now=10.0) == "invalid"
    assert agent.on_neighbour_state(0, 10.0, good, np.array([0, np.inf, 0]), now=10.0) == "invalid"
    assert agent.on_neighbour_state(8, 10.0, good, good, now=10.0) == "unknown_id"  # 8 is not a neighbour of 1
    assert agent.on_neighbour_state(0, 50.0, good, good, now=10.0) == "stale"  # from the future
    assert agent.on_neighbour_state(0, 1.0, good, good, now=10.0) == "stale"  # too old
    assert agent.on_neighbour_state(0, 10.0, good, good, now=10.0) is None
    assert not agent.set_own_path(np.array([]), np.zeros((0, 3)), now=10.0)
    assert not agent.set_own_path(np.array([0.0, 5.0]), np.array([[0, 0, 0], [np.nan, 0, 0]]), now=10.0)
    assert not agent.set_own_path(np.array([5.0, 5.0]), np.zeros((2, 3)), now=10.0)  # non-increasing times
    assert not agent.on_own_state(10.0, np.array([0, np.nan, 0]), good)
    assert dict(agent.dropped) == {"invalid": 3, "unknown_id": 1, "stale": 2, "plans_rejected": 3}


def test_injected_loss_is_seeded_and_near_its_probability():
    counts = []
    for _ in range(2):
        agent = _agent(loss_probability=0.3)
        for k in range(2000):
            agent.on_neighbour_state(0, k * 0.1, np.zeros(3), np.zeros(3), now=k * 0.1)
        counts.append(agent.dropped["injected_loss"])
    assert counts[0] == counts[1]
    assert 0.26 < counts[0] / 2000 < 0.34


@pytest.mark.ros
def test_runtime_parameter_changes_are_validated():
    import rclpy
    from rclpy.parameter import Parameter

    from uav_agent.agent_node import AgentNode

    rclpy.init(args=["--ros-args", "-p", f"formation_config:={REPO / 'config' / 'formation.yaml'}",
                     "-p", f"scenario:={REPO / 'config' / 'scenario1.yaml'}"])
    try:
        node = AgentNode(2)
        rejected = [Parameter("communication_delay", value=-0.5), Parameter("loss_probability", value=1.5),
                    Parameter("extra_delay", value="slow"), Parameter("state_timeout", value=0.0),
                    Parameter("safety_model_margin", value=-1.0), Parameter("safety_filter", value=False)]
        for parameter in rejected:
            result = node.set_parameters([parameter])[0]
            assert not result.successful and result.reason, parameter.name
        assert node.set_parameters([Parameter("communication_delay", value=0.35)])[0].successful
        assert node.agent.link.tau == pytest.approx(0.35)
        assert node.set_parameters([Parameter("loss_probability", value=0.2)])[0].successful
        assert node.agent.link.loss_probability == pytest.approx(0.2)
        assert node.set_parameters([Parameter("safety_model_margin", value=30.0)])[0].successful
        assert node.agent.safety is not None and node.agent.safety.settings.model_margin == 30.0
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


@pytest.mark.ros
def test_the_world_drops_malformed_swarm_commands_and_takes_the_rest():
    import rclpy
    from geometry_msgs.msg import Vector3

    from swarm_msgs.msg import SwarmCommand
    from world_sim.world_node import WorldNode

    rclpy.init(args=["--ros-args", "-p", f"scenario:={REPO / 'config' / 'scenario1.yaml'}"])
    try:
        node = WorldNode()
        node.gate.current_ns = 0
        node._on_swarm_command(SwarmCommand(uav_ids=[1, 2], accelerations=[Vector3(x=1.0)]))  # lengths differ
        assert node.intake.malformed_batches == 1 and not node.intake.received.any()
        node._on_swarm_command(SwarmCommand(uav_ids=[3, 42, 5], accelerations=[
            Vector3(z=2.0), Vector3(z=1.0), Vector3(x=float("nan"))]))  # 42 unknown, UAV 5's command not finite
        assert node.intake.unknown_commands == 1
        assert node.intake.received.nonzero()[0].tolist() == [3] and node.intake.commands[3].tolist() == [0.0, 0.0, 2.0]
        assert node.gate.command_ns[3] == 0 and node.gate.command_ns[5] == -1
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


@pytest.mark.ros
def test_planner_rejects_bad_optimizer_options_at_runtime():
    import rclpy
    from rclpy.parameter import Parameter

    from swarm_planner.planner_node import PlannerNode

    rclpy.init(args=["--ros-args", "-p", f"scenario:={REPO / 'config' / 'scenario1.yaml'}", "-p", "max_iterations:=1",
                     "-p", "n_particles:=2", "-p", "startup_state_wait:=0.0"])
    try:
        node = PlannerNode()
        for name, value in [("fovppso_options", "inertia=linear"), ("pso_options", "w=fast"),
                            ("vppso_options", "pause")]:
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful and name in result.reason, (name, result.reason)
        assert not node.set_parameters([Parameter("fopso_options", value=3)])[0].successful  # rclpy: a string
        assert node.set_parameters([Parameter("fovppso_options", value="beta_rule=shortfall")])[0].successful
        node.stop()
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


@pytest.mark.parametrize(("body", "code"), [("pass", 0), ("raise SystemExit(2)", 2), ("raise RuntimeError('x')", 1)])
def test_a_hanging_teardown_ends_with_the_pending_exit_code(body, code):
    script = ("import time\nfrom swarm_node import lifecycle\ntry:\n    " + body +
              "\nfinally:\n    lifecycle.bound_teardown(0.3)\n    time.sleep(30)\n")
    started = time.monotonic()
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=20)
    assert result.returncode == code and "teardown unfinished after 0.3 s" in result.stderr
    assert time.monotonic() - started < 10

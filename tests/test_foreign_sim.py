"""A foreign simulator in the loop: our planner and agents fly scenario 1 on standard messages only.

tests/ros_helpers/foreign_sim.py imports nothing from this project: it publishes /clock and
nav_msgs/Odometry (heading-only attitude, body-frame twist) and consumes geometry_msgs/AccelStamped.
The agents run with ``state_input: odometry`` and velocity setpoints on; the planner in free
stepping (there is no world_sim to answer). This is the drop-in path for a Gazebo or autopilot bridge.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
import time

import pytest
from conftest import HELPERS, REPO
from process_tools import JsonLines, die_with_parent, stop_process_groups
from run_processes import command, describe, specs

pytestmark = [pytest.mark.slow, pytest.mark.ros]

SCENARIO = REPO / "config" / "scenario1.yaml"
SETPOINT_HORIZON = 0.5


def test_the_foreign_simulator_imports_nothing_of_this_project() -> None:
    tree = ast.parse((HELPERS / "foreign_sim.py").read_text())
    imported = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import)
                for alias in node.names}
    imported |= {node.module.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    ours = {"swarm_msgs", "swarm_topics", "swarm_planner", "swarm_bringup", "swarm_analysis", "uav_agent",
            "world_sim"}
    assert imported and not imported & ours


def test_planner_and_agents_fly_scenario1_in_a_foreign_simulator(tmp_path) -> None:
    def start(name: str, command: list[str]) -> subprocess.Popen:
        log = (tmp_path / f"{name}.log").open("w")
        return subprocess.Popen(command, cwd=REPO, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                                preexec_fn=die_with_parent)

    description = describe(SCENARIO, tmp_path / "run", "--stepping", "free", "--agents-per-process", "9",
                           "--agent-topics", "uav", "--set", "planner:n_particles:=20",
                           "--set", "planner:max_iterations:=30", "--set", "agent:state_input:=odometry",
                           "--set", "agent:velocity_setpoint:=true",
                           "--set", f"agent:setpoint_horizon:={SETPOINT_HORIZON}")
    run = specs(description, monitor=False)  # the planner and the agents of the run; the simulator is foreign
    processes = [start("planner", command(run["planner"])), start("agents", command(run["agents0-8"]))]
    sim = subprocess.Popen([sys.executable, str(HELPERS / "foreign_sim.py"), str(SCENARIO),
                            "--setpoint-horizon", str(SETPOINT_HORIZON)], cwd=REPO, stdout=subprocess.PIPE,
                           stderr=(tmp_path / "sim.log").open("w"), text=True, start_new_session=True,
                           preexec_fn=die_with_parent)
    lines = JsonLines(sim)
    try:
        deadline = time.monotonic() + 420.0
        while sim.poll() is None and time.monotonic() < deadline:
            time.sleep(0.5)
        assert sim.poll() == 0, "foreign simulator did not finish: " + lines.output()[-2000:]
        final = lines.latest()
        assert final is not None and final.get("done"), lines.output()[-2000:]
        assert sorted(final["arrived"]) == list(range(9)), json.dumps(final)
        assert max(final["distances"].values()) < 150.0
        assert final["timeouts"] == 0  # every command came, for every instant
        assert final["setpoints"] > 1000 and final["setpoint_error_max"] < 1e-6
        assert all(p.poll() is None for p in processes), "a node died"
    finally:
        stop_process_groups([sim, *processes])
    planner_log = (tmp_path / "planner.log").read_text()
    assert "plan 0" in planner_log, planner_log[-2000:]
